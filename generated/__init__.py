"""numpy-only modules written by ``grainmech derive``; never edit by hand."""
