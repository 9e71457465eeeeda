# Benchmarks (not tests). Each writes its table under docs/results/.
