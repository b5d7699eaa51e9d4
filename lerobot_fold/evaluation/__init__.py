"""Evaluation harnesses in the simulated workspace: the cost's discrimination of correct and wrong
imitations (`cost_curves`)."""
