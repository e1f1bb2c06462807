"""Figures and players: the plotting style, the figures of chapter 5, GIF animations, the live player."""
