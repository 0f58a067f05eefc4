"""Making the low: repair, simplification (fast-simplification, pymeshlab), parameterization
(xatlas in a child process, projections), and uv-first charts carried from a proxy."""
