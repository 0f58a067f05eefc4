"""The preview: a small software rasterizer in numpy that renders meshes with their maps.

camera.py (view and projection), raster.py (clip, project, scan, z-buffer, perspective-correct
barycentrics), shade.py (texture lookups with mip levels, normal and bump maps, Phong, cube-map
reflections), render.py (a frame, AOVs, the compare sheet).
"""
