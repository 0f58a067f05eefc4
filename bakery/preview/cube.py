"""OpenGL's cube-map layout, which the shading, its compiled loops and envmap all read."""

# face order +X, -X, +Y, -Y, +Z, -Z (OpenGL); for each: (major axis, its sign, (sc axis, sign),
# (tc axis, sign))
FACES = [(0, 1, (2, -1), (1, -1)), (0, -1, (2, 1), (1, -1)), (1, 1, (0, 1), (2, 1)), (1, -1, (0, 1), (2, -1)),
         (2, 1, (0, 1), (1, -1)), (2, -1, (0, -1), (1, -1))]
