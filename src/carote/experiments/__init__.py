"""Reproductions of the thesis's figures and tables."""
