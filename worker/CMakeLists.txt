# relief_render: shapes, intersector, cache, Embree adapter, shading, film, and
# the relief-worker daemon. Not built yet: the renderer issue adds it here.
