"""The bake itself: the high's scenes in Embree (rays), where rays start (raysource), texels
and samples in UV space (texels), the loop over bands (tiles), what each map samples at a hit
(samplers) and the map kinds as a table (maps), light at the surface (occlusion), tangent
frames (tangents) and the tangent-space encoding (encode), padding (dilate) and mip chains
(mips); with what the maps read of the high (normals by angle, curvature, surface), name
matching of parts, UDIM tiles and texture lookups (sampling)."""
