"""Diagram builders: they only wire the blocks of `systems/` around the plant."""
