"""`hfsim aircraft list` and `hfsim aircraft check`: an airframe's trim and pitch response."""
