"""The 33-DOF model against the authors' MATLAB code, run under GNU Octave."""
