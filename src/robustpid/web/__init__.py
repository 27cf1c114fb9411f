"""The tuning page in the browser: ``robustpid tune PLANT --web``.

A response-time and a robustness slider drive :func:`robustpid.tuning.tune_for`; the gains move
with them or alone; the page draws the linear loop's step, load and control responses, its Bode
and Nyquist plots, the rig's nonlinear simulation beside them, and a table of the figures, with
a pin to compare two designs and an export of the gains. Needs the ``web`` extra (starlette,
uvicorn, plotly); every asset is served from this machine.

- :mod:`~robustpid.web.compute`: the loop (:class:`Target`), the checked requests and what
  each computes;
- :mod:`~robustpid.web.app`: the Starlette app and its server (:func:`serve`,
  :class:`WebServer`).
"""

from robustpid.web.app import WebServer, create_app, serve
from robustpid.web.compute import RequestError, Target, fopdt_target, plant_target

__all__ = [
    "RequestError",
    "Target",
    "WebServer",
    "create_app",
    "fopdt_target",
    "plant_target",
    "serve",
]
