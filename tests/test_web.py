"""The tuning page's server (robustpid.web), endpoint by endpoint, through Starlette's TestClient.

Every value from the page is checked (HTTP 400 and a message naming the field), the answers
agree with the library's one definition of each figure (tune_for, the robustness report, the
step metrics), and the page's assets are the package's own and the installed plotly's.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("starlette")
pytest.importorskip("plotly")
pytest.importorskip("control")

from starlette.testclient import TestClient

from robustpid import PID
from robustpid.tuning import tune_for
from robustpid.tuning.models import PIDGains
from robustpid.tuning.report import robustness_report
from robustpid.web import app as web_app
from robustpid.web import compute
from robustpid.web.compute import Target, fopdt_target, plant_target

ROOT = Path(__file__).resolve().parents[1]
BASE = "http://127.0.0.1"


@pytest.fixture(scope="module")
def pendulum() -> Target:
    return plant_target("pendulum")


@pytest.fixture(scope="module")
def client(pendulum: Target) -> Any:
    with TestClient(web_app.create_app(pendulum), base_url=BASE) as c:
        yield c


def _design(client: Any, tau: float, pm: float = 60.0) -> dict[str, Any]:
    r = client.post("/api/design", json={"response_time_s": tau, "phase_margin_deg": pm})
    assert r.status_code == 200, r.text
    return r.json()


def test_the_page_and_its_assets_are_served_locally(client: Any) -> None:
    page = client.get("/")
    assert page.status_code == 200 and "text/html" in page.headers["content-type"]
    assert "script-src 'self'" in page.headers["content-security-policy"]
    html = page.text
    assert "http://" not in html and "https://" not in html  # nothing from the network
    for name in ("app.js", "style.css"):
        r = client.get(f"/static/{name}")
        assert r.status_code == 200 and len(r.content) > 500
        assert "https://" not in r.text
    js = client.get("/plotly.min.js")
    assert js.status_code == 200
    assert js.content == web_app.plotly_js().read_bytes()
    # the bundle is the installed package's, never a copy in the repository
    assert not list((ROOT / "src").rglob("plotly*.js"))


@pytest.mark.parametrize(
    "path", ["/static/compute.py", "/static/..%2Fcompute.py", "/static/index.htm", "/etc/passwd"]
)
def test_no_other_file_is_served(client: Any, path: str) -> None:
    assert client.get(path).status_code == 404


def test_only_the_loopback_names_are_answered(pendulum: Target) -> None:
    with TestClient(web_app.create_app(pendulum), base_url="http://evil.example") as c:
        assert c.get("/api/target").status_code == 400


def test_the_design_is_tune_for_at_two_over_the_response_time(
    client: Any, pendulum: Target
) -> None:
    info = client.get("/api/target").json()
    tau = 1.3 * info["nominal_response_time_s"]
    got = _design(client, tau, 55.0)
    want = tune_for(pendulum.spec, bandwidth_rad_s=2.0 / tau, phase_margin_deg=55.0)
    assert got["bandwidth_rad_s"] == pytest.approx(2.0 / tau)
    for key in ("kp", "ki", "kd"):
        assert got["gains"][key] == pytest.approx(getattr(want, key), rel=1e-12)
    assert got["gains"]["d_cutoff_hz"] == pytest.approx(want.d_cutoff_hz, rel=1e-12)


def test_an_infeasible_design_is_422_with_tune_for_s_reason(client: Any) -> None:
    info = client.get("/api/target").json()
    fastest = info["response_time_range_s"][0]  # far beyond the sample rate's limit
    r = client.post("/api/design", json={"response_time_s": fastest, "phase_margin_deg": 60})
    assert r.status_code == 422
    body = r.json()
    assert body["field"] == "response_time_s" and "rad/s" in body["error"]


def _gains_of(client: Any) -> dict[str, Any]:
    info = client.get("/api/target").json()
    return dict(_design(client, info["nominal_response_time_s"])["gains"])


def test_the_linear_view_agrees_with_the_robustness_report(client: Any, pendulum: Target) -> None:
    gains = _gains_of(client)
    lin = client.post("/api/linear", json=gains).json()
    rob = client.post("/api/robustness", json=gains).json()
    g = PIDGains(gains["kp"], gains["ki"], gains["kd"])
    rep = robustness_report(
        pendulum.model,
        g,
        derivative_cutoff_hz=gains["d_cutoff_hz"],
        step_size=pendulum.spec.step_size,
        duration=lin["t"][-1],
    )
    fig = lin["figures"]
    # the page's fast responses (continuous loop, Pade delay) against the report's sampled loop
    assert fig["rise_time_s"] == pytest.approx(rep.step["rise_time_s"], rel=0.05)
    assert fig["overshoot_pct"] == pytest.approx(rep.step["overshoot_pct"], abs=1.0)
    assert fig["settling_time_s"] == pytest.approx(rep.step["settling_time_s"], rel=0.05)
    assert rob["phase_margin_deg"] == pytest.approx(rep.phase_margin_deg, abs=1e-6)
    assert rob["ms"] == pytest.approx(rep.ms, rel=1e-4)
    assert rob["gain_margin_db"] == pytest.approx(20 * math.log10(rep.gain_margin), rel=1e-4)
    assert rob["bandwidth_rad_s"] == pytest.approx(rep.bandwidth_rad_s, rel=1e-4)
    # the Bode's crossover marker is the report's crossover, the Nyquist's Ms its Ms
    (gc,) = lin["markers"]["gain_crossovers"]
    assert gc["w"] == pytest.approx(rep.crossover_rad_s, rel=0.01)
    assert gc["pm_deg"] == pytest.approx(rep.phase_margin_deg, abs=0.5)
    assert lin["nyquist"]["ms"] == pytest.approx(rep.ms, rel=0.01)
    # the traces are finite, one value a time
    n = len(lin["t"])
    assert n == compute.TIME_POINTS
    assert all(len(lin[k]["y"]) == n for k in ("step", "load"))
    assert all(v is not None for v in lin["step"]["y"])


def test_the_nonlinear_run_keeps_the_command_inside_the_limits(
    client: Any, pendulum: Target
) -> None:
    gains = _gains_of(client)
    gains["kp"] *= 4.0  # a hard push: the command saturates
    r = client.post("/api/nonlinear", json={**gains, "output_rate_limit": 20.0})
    assert r.status_code == 200, r.text
    nl = r.json()
    lo, hi = pendulum.spec.output_limits
    u = [v for v in nl["u"] if v is not None]
    assert min(u) >= lo - 1e-12 and max(u) <= hi + 1e-12
    assert max(u) == pytest.approx(hi) or min(u) == pytest.approx(lo)  # it did saturate
    # the slew limit: no step between recorded samples faster than 20 N m/s
    t = nl["t"]
    rates = [abs(u[i + 1] - u[i]) / (t[i + 1] - t[i]) for i in range(len(u) - 1)]
    assert max(rates) <= 20.0 * 1.001
    assert 0.0 < nl["load_at"] < t[-1]


def test_the_linear_load_response_is_the_simulated_one() -> None:
    # the DC motor's load is a torque: as the command step that moves the state alike
    # (load_as_input), the linear model's load response must be the rig's (up to the noise)
    target = plant_target("dc_motor")
    assert target.load_input < 0  # a load torque against the motion: less voltage
    with TestClient(web_app.create_app(target), base_url=BASE) as c:
        info = c.get("/api/target").json()
        gains = _design(c, info["nominal_response_time_s"])["gains"]
        lin = c.post("/api/linear", json=gains).json()
        nl = c.post("/api/nonlinear", json=gains).json()
    y0 = target.spec.y0
    linear_peak = min(y - y0 for y in lin["load"]["y"])
    setpoint = y0 + target.spec.step_size
    after = [y - setpoint for t, y in zip(nl["t"], nl["y"], strict=True) if t >= nl["load_at"]]
    noise = 3.0 * target.spec.noise_std
    assert linear_peak < -5.0 * target.spec.noise_std  # a load the noise does not hide
    assert min(after) == pytest.approx(linear_peak, abs=0.15 * abs(linear_peak) + noise)


def test_the_export_is_a_python_line_that_builds_that_pid(client: Any, pendulum: Target) -> None:
    gains = _gains_of(client)
    ex = client.post("/api/linear", json=gains).json()["export"]
    pid = eval(ex["python"], {"PID": PID})  # the test's own check of the line it shows
    assert (pid.kp, pid.ki, pid.kd) == (gains["kp"], gains["ki"], gains["kd"])
    assert pid.derivative_cutoff_hz == gains["d_cutoff_hz"]
    assert tuple(pid.output_limits) == pendulum.spec.output_limits
    data = json.loads(json.dumps(ex["json"]))
    assert data["kp"] == gains["kp"] and data["target"] == "pendulum"


GOOD = {"kp": 1.0, "ki": 0.5, "kd": 0.1, "d_cutoff_hz": 20.0}
BAD = [
    ({**GOOD, "kp": "abc"}, "kp", "number"),
    ({**GOOD, "kp": -1.0}, "kp", ">= 0"),
    ({**GOOD, "ki": 1e300}, "ki", "<="),
    ({**GOOD, "kd": True}, "kd", "number"),
    ({**GOOD, "kp": None}, "kp", "empty"),
    ({**GOOD, "d_cutoff_hz": 0.0}, "d_cutoff_hz", "> 0"),
    ({**GOOD, "d_cutoff_hz": 500.0}, "d_cutoff_hz", "Nyquist"),
    ({**GOOD, "d_cutoff_hz": [1]}, "d_cutoff_hz", "number"),
    ({k: v for k, v in GOOD.items() if k != "ki"}, "ki", "missing"),
    ({**GOOD, "__class__": 1}, "__class__", "unknown"),
]


@pytest.mark.parametrize(("body", "field", "words"), BAD, ids=[f for _, f, _ in BAD])
@pytest.mark.parametrize("kind", ["linear", "robustness", "nonlinear"])
def test_a_bad_value_is_400_naming_the_field(
    client: Any, kind: str, body: dict[str, Any], field: str, words: str
) -> None:
    r = client.post(f"/api/{kind}", json=body)
    assert r.status_code == 400
    data = r.json()
    assert data["field"] == field and words in data["error"]


@pytest.mark.parametrize(
    ("raw", "words"),
    [
        (b'{"kp": NaN, "ki": 0, "kd": 0, "d_cutoff_hz": null}', "not JSON"),
        (b'{"kp": Infinity, "ki": 0, "kd": 0, "d_cutoff_hz": null}', "not JSON"),
        (b"kp=1", "not JSON"),
        (b"[1, 2]", "JSON object"),
        (b"\xff\xfe", "not JSON"),
    ],
)
def test_a_body_that_is_not_a_json_object_of_numbers_is_400(
    client: Any, raw: bytes, words: str
) -> None:
    r = client.post("/api/linear", content=raw, headers={"content-type": "application/json"})
    assert r.status_code == 400 and words in r.json()["error"]


def test_a_large_body_is_refused(client: Any) -> None:
    r = client.post("/api/linear", content=b" " * (web_app.MAX_BODY_BYTES + 1))
    assert r.status_code == 413


def test_the_design_fields_are_checked(client: Any) -> None:
    for body, field in [
        ({"response_time_s": 0.0, "phase_margin_deg": 60}, "response_time_s"),
        ({"response_time_s": 1e9, "phase_margin_deg": 60}, "response_time_s"),
        ({"response_time_s": 0.1, "phase_margin_deg": 95}, "phase_margin_deg"),
        ({"response_time_s": 0.1, "phase_margin_deg": "60"}, "phase_margin_deg"),
    ]:
        r = client.post("/api/design", json=body)
        assert r.status_code == 400 and r.json()["field"] == field, r.text


def test_an_older_request_is_superseded_by_a_newer_one(client: Any) -> None:
    page = {**GOOD, "client": 7.0}
    assert client.post("/api/linear", json={**page, "seq": 1e6}).status_code == 200
    r = client.post("/api/linear", json={**page, "seq": 1e6 - 1})
    assert r.status_code == 409
    assert client.post("/api/linear", json={**page, "seq": 1e6 + 1}).status_code == 200
    # another page's numbers are its own, and the other kinds' too
    assert client.post("/api/linear", json={**page, "client": 8.0, "seq": 1}).status_code == 200
    assert client.post("/api/robustness", json={**page, "seq": 1}).status_code == 200


def test_a_fopdt_target_is_checked_and_tuned() -> None:
    for args in [(0.0, 1.0, 0.1), (1.0, -1.0, 0.1), (1.0, 1.0, -0.1), (1.0, math.nan, 0.0)]:
        with pytest.raises(ValueError):
            fopdt_target(*args)
    with pytest.raises(TypeError):
        fopdt_target("1", 1.0, 0.1)  # type: ignore[arg-type]
    target = fopdt_target(2.0, 1.0, 0.3)
    assert target.model.delay == pytest.approx(0.3)
    assert target.spec.rate_hz * 0.3 == pytest.approx(round(target.spec.rate_hz * 0.3))
    with TestClient(web_app.create_app(target), base_url=BASE) as c:
        got = _design(c, 1.2)
        lin = c.post("/api/linear", json=got["gains"]).json()
        (gc,) = lin["markers"]["gain_crossovers"]
        assert gc["w"] == pytest.approx(2.0 / 1.2, rel=0.05)
        assert gc["pm_deg"] == pytest.approx(60.0, abs=2.0)


def test_a_host_other_than_loopback_warns_and_the_browser_opens_the_page(
    pendulum: Target, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    class Fake:
        def __init__(self, target: Target, host: str, port: int) -> None:
            self.host = host

        def start(self) -> str:
            return "http://192.0.2.1:1/"

        def wait(self) -> None:
            pass

        def stop(self) -> None:
            pass

    monkeypatch.setattr(web_app, "WebServer", Fake)
    assert web_app.serve(pendulum, host="0.0.0.0", open_browser=False) == 0
    out = capsys.readouterr()
    assert "warning" in out.err and "0.0.0.0" in out.err
    assert "http://192.0.2.1:1/" in out.out
    opened: list[str] = []
    monkeypatch.setattr(web_app.webbrowser, "open", opened.append)
    web_app.serve(pendulum, host="127.0.0.1", open_browser=True)
    assert "warning" not in capsys.readouterr().err
    assert opened == ["http://192.0.2.1:1/"]  # the page, in the default browser


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--web", "--fopdt", "1,2"], "K,T,L"),
        (["--web", "--fopdt", "1,0,0.1"], "> 0"),
        (["--web", "--fopdt", "1,nan,0.1"], "finite"),
        (["pendulum", "--web", "--fopdt", "1,1,0.1"], "no plant"),
        (["--fopdt", "1,1,0.1"], "--web"),
        (["pendulum", "--port", "0"], "--web"),
        (["pendulum", "--web", "--host", "a b"], "host"),
        (["pendulum", "--web", "--method", "relay"], "--method"),
        ([], "plant"),
    ],
)
def test_the_cli_refuses_a_bad_web_request_in_one_line(argv: list[str], words: str) -> None:
    import contextlib
    import io

    from robustpid.cli import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        status = main(["tune", *argv])
    lines = err.getvalue().strip().splitlines()
    assert status == 2 and len(lines) == 1 and words in lines[0], err.getvalue()


@pytest.mark.slow
def test_the_command_serves_the_page_and_stops_on_ctrl_c() -> None:
    import signal

    env = {**__import__("os").environ, "PYTHONPATH": str(ROOT / "src")}
    with subprocess.Popen(
        [sys.executable, "-m", "robustpid", "tune", "dc_motor", "--web", "--no-browser"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    ) as proc:
        try:
            assert proc.stdout is not None and proc.stderr is not None
            line = proc.stdout.readline()
            url = line[line.index("http://") :].split()[0]
            assert url.startswith("http://127.0.0.1:")
            with urllib.request.urlopen(url + "api/target", timeout=30) as r:
                assert json.load(r)["name"] == "dc_motor"
            proc.send_signal(signal.SIGINT)
            start = time.monotonic()
            status = proc.wait(timeout=10)
            assert time.monotonic() - start < 2.0
            assert status == 130
            assert "Traceback" not in proc.stderr.read()
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
