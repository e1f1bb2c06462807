"""Measures and claims: analysis of generated motion and the metrics tables of chapter 5."""
