"""Files in and out: the numpy mesh readers, the materials and textures a mesh file names,
images (OpenImageIO), the low written for engines (glTF, OBJ), the map tools on files, and a
bake's outputs, staged and moved into place together."""
