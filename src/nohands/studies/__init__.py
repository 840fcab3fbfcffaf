"""Studies at scale: grids of solve cases, the result store, exports and the thesis
reproduction (docs/guide.md)."""
