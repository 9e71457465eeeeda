# The relief user CLI (render, submit, status, shader ...). Not built yet: the
# shading-language and renderer issues add its subcommands here.
