"""Analyses that combine renderers and metrics: the error budget along the effect ladder."""
