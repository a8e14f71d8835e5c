"""Viewers: the meshcat viewer (live, replay, standalone HTML) and figures."""
