"""Package data: inkgraph's graphs."""
