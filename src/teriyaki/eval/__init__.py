"""Evaluation: metrics and reports in the form of the paper's Table 2."""
