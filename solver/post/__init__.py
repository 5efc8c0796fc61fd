"""Post-processing: from state histories to what an engineer reads and files.

* :mod:`solver.post.measure` — monitor series and wheel–rail contact forces;
* :mod:`solver.post.signal` — the deck-acceleration low-pass filter;
* :mod:`solver.post.results` — the results document and its CSV;
* :mod:`solver.post.envelope` — several trains: their envelope;
* :mod:`solver.post.checks` — code checks (EN 1990 A2, EN 1991-2);
* :mod:`solver.post.plots` — figures (matplotlib's object API).
"""
