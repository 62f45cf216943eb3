"""Ending a controller's fit worker for sure (no process outlives the cell)."""

from __future__ import annotations

import logging

from teleweld.control import HandoverController

__all__ = ["close_controller"]

_log = logging.getLogger("teleweld.cell")


def close_controller(controller: HandoverController | None) -> None:
    """Stop the controller's fit worker and make sure no worker process outlives us.

    ``HandoverController.close`` shuts its executor down without waiting. A
    ``ProcessPoolExecutor`` shut down that way sometimes leaves its worker running (seen
    under load: the service process then hangs at exit joining it, and the worker is
    orphaned when the service is killed), so the service joins the worker itself and
    terminates it if it has not ended within 2 s.
    """
    executor = getattr(controller, "_executor", None)
    workers = list((getattr(executor, "_processes", None) or {}).values())
    close = getattr(controller, "close", None)
    if close is not None:
        close()
    for worker in workers:
        worker.join(2.0)
        if worker.is_alive():
            _log.warning("fit worker %s did not stop by itself: terminating it", worker.pid)
            worker.terminate()
            worker.join(2.0)
