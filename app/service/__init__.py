"""The service: what the routes do besides HTTP, each route calling one function here.

* :mod:`app.service.jobs` — the job service: validate, plan (size), store and dispatch a sweep; used by the
  jobs and the studies routes;
* :mod:`app.service.studies` — a parametric study (expanded by :mod:`solver.study`) as one job per variant;
* :mod:`app.service.results` — results documents (an envelope over trains too), JSON and CSV;
* :mod:`app.service.history` — the time history of one speed, solved on demand;
* :mod:`app.service.figures` — every figure the API draws (:mod:`solver.post.plots` draws), as PNG or SVG;
* :mod:`app.service.dispatch` and :mod:`app.service.reaper` — sending blocks to the queue, and sending again
  what a failure lost.

What the API and the worker share (settings, the store, the queue, the model cache) is in :mod:`app.core`.
"""
