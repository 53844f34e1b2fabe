"""The three-link horizontal-plane lizard of the paper's section 2 and appendix A1."""
