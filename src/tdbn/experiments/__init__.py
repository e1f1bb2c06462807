"""Experiments and studies: the config, the scenarios, the pipeline stages."""
