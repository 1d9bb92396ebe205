"""``nnbs bench``: the benchmark rows (:mod:`.rows`), each measured in its own process
(:mod:`.runner`), and their report (:mod:`.report`)."""

__all__: list[str] = []
