"""The humanoid: its model files, its discrete SAP plant, frames, limits and standing pose."""
