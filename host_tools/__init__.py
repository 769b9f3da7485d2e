"""Bench and post-flight tools: flight logs, phase segmentation, plots, radio trials."""
