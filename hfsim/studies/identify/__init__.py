"""`hfsim identify`: multisine identification of a pilot-plus-aircraft pitch loop (docs/pilots.md)."""
