"""`bakery lightmap`: a scene's light map by path tracing: the scene (scene.py), the estimator
(tracer.py), the bake (bake.py), denoising (denoise.py) and the files (files.py)."""
