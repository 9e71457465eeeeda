# relief_proto: the wire schema (.proto) and the scene/job codecs.
# Not built yet: the render-farm issue adds the schema and its library here.
