"""The 15-body, 33-DOF biomechanical lizard (paper sections 3-4, appendix A2)."""
