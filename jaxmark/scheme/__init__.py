"""jaxmark.scheme: keys, patches and charts, sampling, the lattice, the
closed-loop embedder and the detection statistics (Section IV)."""
