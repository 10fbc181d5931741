"""Running models: the pipeline and its phases, one job per module.

:func:`run` (``bemdem.run``) builds (:mod:`.build`), solves (:mod:`.single`,
:mod:`.coupled`, :mod:`.condensed`, :mod:`.staged` with :mod:`.excavation` and
:mod:`.state`), probes (:mod:`.probes`), validates (:mod:`.validation`,
:mod:`.opening`) and writes (:mod:`.outputs`, :mod:`.figures`); subdomain kinds are a
registry (:mod:`.kinds`); results come back in memory (:mod:`.result`) and progress as
typed events (:mod:`.events`, :mod:`.progress`).
"""

from bemdem.runner.events import StopRun
from bemdem.runner.pipeline import run, run_model
from bemdem.runner.result import Result, SubdomainResult

__all__ = ["run", "run_model", "Result", "SubdomainResult", "StopRun"]
