# relief_coordinator: HTTP API, scheduler, SQLite store, tile assembly, and the
# relief-coordinator daemon. Not built yet: the render-farm issue adds it here.
