"""Views of results: plots, fuzzy surfaces, the Meshcat HTML animation.

They read results; they never compute them.
"""
