"""Speed benchmarks of the pipeline stages; each module returns a typed result with a ``format()`` method."""
