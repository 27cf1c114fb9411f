"""The tuning page's server: a small ASGI app (Starlette) run by uvicorn.

It serves one page (``static/index.html``, ``app.js``, ``style.css``: package data), Plotly's
JavaScript from the installed ``plotly`` package (its bundled ``package_data/plotly.min.js``,
found at run time), and four JSON endpoints, each a POST of a JSON object that
:func:`robustpid.web.compute.check_request` checks before anything is computed:

=================== ==============================================================
``/api/design``     ``response_time_s``, ``phase_margin_deg`` -> the gains of ``tune_for``
``/api/linear``     the gains -> the linear plots and step figures (redrawn on each move)
``/api/robustness`` the gains -> margins, Ms, bandwidth (the robustness report)
``/api/nonlinear``  the gains (and ``output_rate_limit``) -> the rig's simulation
=================== ==============================================================

``GET /api/target`` describes the loop. A refused value is HTTP 400 with ``{"error": message,
"field": name}``; a design that cannot be met is 422 in the same form. A request carries the
page's request number ``seq`` and its random ``client`` number: a request older than the newest
of its kind already seen from that page is answered 409 without being computed (a newer slider
position supersedes it). Nothing from the page is executed or used as a path; the server answers
only to the host names it listens on.
"""

from __future__ import annotations

import importlib.resources
import importlib.util
import json
import math
import sys
import threading
import time
import webbrowser
from collections.abc import Callable
from pathlib import Path
from typing import Any

from robustpid.web import compute
from robustpid.web.compute import RequestError, Target

__all__ = ["LOOPBACK_HOSTS", "MAX_BODY_BYTES", "WebServer", "create_app", "plotly_js", "serve"]

#: The host names that mean this machine only.
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
#: The largest request body accepted [bytes].
MAX_BODY_BYTES = 16_384
#: How many (page, request kind) sequence numbers the server keeps.
_MAX_CLIENTS = 256
#: The page's own files (package data), by the name they are served under.
_STATIC = {
    "index.html": "text/html; charset=utf-8",
    "app.js": "text/javascript; charset=utf-8",
    "style.css": "text/css; charset=utf-8",
}
# Plotly sets inline styles (and draws its modebar icons as data: URIs)
_CSP = (
    "default-src 'none'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data: blob:; connect-src 'self'; font-src 'self' data:; "
    "base-uri 'none'; form-action 'none'; frame-ancestors 'none'"
)
_HEADERS = {
    "Content-Security-Policy": _CSP,
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-store",
}


class _SupersededError(Exception):
    # a request older than the newest of its kind: not computed
    pass


def plotly_js() -> Path:
    """The installed ``plotly`` package's bundled ``plotly.min.js`` (served as ``/plotly.min.js``).

    Raises
    ------
    ImportError
        If plotly is not installed (the ``web`` extra), or its bundle is missing.
    """
    spec = importlib.util.find_spec("plotly")
    if spec is None or not spec.submodule_search_locations:
        raise ImportError("the tuning page needs plotly: pip install 'robustpid[web]'")
    for folder in spec.submodule_search_locations:
        path = Path(folder) / "package_data" / "plotly.min.js"
        if path.is_file():
            return path
    raise ImportError("the installed plotly has no package_data/plotly.min.js")


def _static(name: str) -> bytes:
    return importlib.resources.files("robustpid.web").joinpath("static").joinpath(name).read_bytes()


_WORK: dict[str, Callable[[Target, dict[str, float | None]], dict[str, Any]]] = {
    "design": compute.design,
    "linear": compute.linear_view,
    "robustness": compute.robustness,
    "nonlinear": compute.nonlinear_view,
}


def create_app(target: Target, *, allowed_hosts: tuple[str, ...] = LOOPBACK_HOSTS) -> Any:
    """The Starlette app of the tuning page for ``target``.

    Parameters
    ----------
    target : Target
        The loop to tune (:func:`robustpid.web.compute.plant_target`,
        :func:`~robustpid.web.compute.fopdt_target`).
    allowed_hosts : tuple of str
        Host names the app answers to (the ``Host`` header; others get 400): the loopback
        names by default, which keeps a page of another site from reaching the server through
        a name that resolves here; ``("*",)`` for any.
    """
    from starlette.applications import Starlette
    from starlette.concurrency import run_in_threadpool
    from starlette.middleware import Middleware
    from starlette.middleware.trustedhost import TrustedHostMiddleware
    from starlette.requests import Request
    from starlette.responses import FileResponse, Response
    from starlette.routing import Route

    plotly_path = plotly_js()
    pages = {name: _static(name) for name in _STATIC}
    newest: dict[tuple[float | None, str], float] = {}  # (client, kind) -> its newest seq
    lock = threading.Lock()

    def respond(data: object, status: int = 200) -> Response:
        body = json.dumps(data, allow_nan=False, separators=(",", ":"))
        return Response(body, status, media_type="application/json", headers=_HEADERS)

    def error(message: str, status: int, field: str | None = None) -> Response:
        return respond({"error": message, "field": field}, status)

    async def index(request: Request) -> Response:
        return Response(pages["index.html"], media_type=_STATIC["index.html"], headers=_HEADERS)

    async def static(request: Request) -> Response:
        name = request.path_params["name"]
        if name not in _STATIC or name == "index.html":
            return error("not found", 404)
        return Response(pages[name], media_type=_STATIC[name], headers=_HEADERS)

    async def plotly(request: Request) -> Response:
        headers = {**_HEADERS, "Cache-Control": "max-age=3600"}
        return FileResponse(plotly_path, media_type=_STATIC["app.js"], headers=headers)

    async def describe(request: Request) -> Response:
        return respond(target.describe())

    def run(kind: str, values: dict[str, float | None]) -> dict[str, Any]:
        seq, key = values.get("seq"), (values.get("client"), kind)
        with lock:
            if seq is not None:
                if seq < newest.get(key, -math.inf):
                    raise _SupersededError
                newest.pop(key, None)
                newest[key] = seq
                while len(newest) > _MAX_CLIENTS:  # the oldest pages' numbers go first
                    del newest[next(iter(newest))]
        start = time.perf_counter()
        out = _WORK[kind](target, values)
        out["seq"] = seq
        out["server_ms"] = round(1000.0 * (time.perf_counter() - start), 2)
        return out

    def endpoint(kind: str) -> Callable[[Request], Any]:
        async def handle(request: Request) -> Response:
            body = await request.body()
            if len(body) > MAX_BODY_BYTES:
                return error(f"the request is larger than {MAX_BODY_BYTES} bytes", 413)
            try:
                data = json.loads(body, parse_constant=_no_constant)
            except (ValueError, UnicodeDecodeError):
                return error("the request is not JSON", 400)
            try:
                values = compute.check_request(kind, data, target)
                return respond(await run_in_threadpool(run, kind, values))
            except _SupersededError:
                return error("superseded by a newer request", 409)
            except compute.InfeasibleRequestError as exc:
                return error(str(exc), 422, exc.field)
            except RequestError as exc:
                return error(str(exc), 400, exc.field)
            except (ValueError, ArithmeticError, LookupError) as exc:
                # the computation could not be done for these values (e.g. a degenerate loop)
                return error(f"could not compute it: {exc}", 422)

        return handle

    routes = [
        Route("/", index),
        Route("/static/{name}", static),
        Route("/plotly.min.js", plotly),
        Route("/api/target", describe),
        *(Route(f"/api/{kind}", endpoint(kind), methods=["POST"]) for kind in _WORK),
    ]
    return Starlette(
        routes=routes,
        middleware=[Middleware(TrustedHostMiddleware, allowed_hosts=list(allowed_hosts))],
    )


def _no_constant(name: str) -> float:
    # JSON's non-standard NaN / Infinity are refused like any other bad value
    raise ValueError(f"{name} is not a number JSON allows")


class WebServer:
    """The page's server on a thread: ``start()``, ``url``, ``stop()`` (within a second).

    Parameters
    ----------
    target : Target
        The loop to tune.
    host : str
        Address to listen on (default: this machine only).
    port : int
        TCP port; 0 picks a free one (see :attr:`url` once started).
    """

    def __init__(self, target: Target, host: str = "127.0.0.1", port: int = 0) -> None:
        import uvicorn

        loopback = host in LOOPBACK_HOSTS
        app = create_app(target, allowed_hosts=LOOPBACK_HOSTS if loopback else ("*",))
        config = uvicorn.Config(
            app, host=host, port=port, log_level="warning", lifespan="off", access_log=False
        )
        config.timeout_graceful_shutdown = 1
        self.host = host
        self._server = uvicorn.Server(config)
        self._thread = threading.Thread(target=self._server.run, name="robustpid-web", daemon=True)

    def start(self, timeout_s: float = 30.0) -> str:
        """Start listening; returns :attr:`url`.

        Parameters
        ----------
        timeout_s : float
            How long to wait for the server to listen [s].

        Raises
        ------
        OSError
            If it did not start (e.g. the port is taken).
        """
        self._thread.start()
        deadline = time.monotonic() + timeout_s
        while not self._server.started:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                raise OSError(f"the tuning page's server did not start on {self.host}")
            time.sleep(0.02)
        return self.url

    @property
    def port(self) -> int:
        """The port listened on."""
        for server in self._server.servers:
            for sock in server.sockets:
                return int(sock.getsockname()[1])
        raise OSError("not listening")

    @property
    def url(self) -> str:
        """``http://HOST:PORT/``."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    def wait(self, poll_s: float = 0.1) -> None:
        """Block until the server stops (Ctrl-C in the main thread interrupts the wait).

        Parameters
        ----------
        poll_s : float
            How often to look [s].
        """
        while self._thread.is_alive():
            self._thread.join(poll_s)

    def stop(self) -> None:
        """Stop listening and end the thread (within about a second)."""
        self._server.should_exit = True
        self._server.force_exit = True
        self._thread.join(2.0)


def serve(
    target: Target,
    *,
    host: str = "127.0.0.1",
    port: int = 0,
    open_browser: bool = True,
    announce: Callable[[str], None] | None = None,
) -> int:
    """Run the tuning page until Ctrl-C; returns 0.

    Prints the URL on stdout (or hands it to ``announce``), warns on stderr when ``host`` is
    not this machine's loopback, and opens the page with :mod:`webbrowser` unless
    ``open_browser`` is false. Ctrl-C (``KeyboardInterrupt``) stops the server within a second
    and is re-raised.

    Parameters
    ----------
    target : Target
        The loop to tune.
    host : str
        Address to listen on.
    port : int
        TCP port, 0 for a free one.
    open_browser : bool
        Whether to open the page in the default browser.
    announce : callable or None
        ``(url) -> None``, called once the server listens; ``None``: print it.
    """
    if host not in LOOPBACK_HOSTS:
        print(
            f"robustpid tune: warning: listening on {host}, not only this machine: anyone who "
            "can reach it can use the page (it runs simulations on request)",
            file=sys.stderr,
            flush=True,
        )
    server = WebServer(target, host, port)
    url = server.start()
    if announce is not None:
        announce(url)
    else:
        print(f"the tuning page of {target.label}: {url} (Ctrl-C stops it)", flush=True)
    if open_browser:
        webbrowser.open(url)
    try:
        server.wait()
    finally:
        server.stop()
    return 0
