"""Package data: inkgraph's shaders."""
