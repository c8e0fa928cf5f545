"""Section 4 beside the paper: the reproduction of Tables 1-4, its findings and figures."""
