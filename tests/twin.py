"""A slow, literal second implementation of the documented PID law, for cross-checking.

robustpid compiles one specialised update function per configuration (robustpid._law). This twin
implements the same documented behaviour the plain way, one ``if`` per option, without sharing
any code with the package, so a wrong flag in the template shows up as a disagreement.
"""

from __future__ import annotations

import math
from collections.abc import Callable

INF = math.inf


class TwinPID:
    def __init__(
        self,
        kp: float,
        ki: float = 0.0,
        kd: float = 0.0,
        *,
        output_limits: tuple[float | None, float | None] = (None, None),
        anti_windup: str = "clamp",
        integral_limits: tuple[float | None, float | None] = (None, None),
        tracking_time: float | None = None,
        derivative_on: str = "measurement",
        derivative_cutoff_hz: float | None = None,
        setpoint_weight: float = 1.0,
        output_rate_limit: float | None = None,
        feedforward: float = 0.0,
        error_map: Callable[[float], float] | None = None,
        dt_policy: str = "measured",
        nominal_dt: float | None = None,
        dt_limits: tuple[float, float] | None = None,
        max_dt: float | None = None,
        starting_output: float | None = None,
        deadband: float = 0.0,
        direction: str = "direct",
    ) -> None:
        self.kp, self.ki, self.kd, self.b = kp, ki, kd, setpoint_weight
        self.band = deadband
        self.reverse = direction == "reverse"
        lo, hi = output_limits
        self.lo = -INF if lo is None else lo
        self.hi = INF if hi is None else hi
        ilo, ihi = integral_limits
        self.ilo = -INF if ilo is None else ilo
        self.ihi = INF if ihi is None else ihi
        self.aw = anti_windup
        self.tt = tracking_time
        self.d_on_error = derivative_on == "error"
        self.fc = derivative_cutoff_hz
        self.rate = output_rate_limit
        self.ff = feedforward
        self.emap = error_map if error_map is not None else (lambda x: x)
        self.emap_given = error_map is not None
        self.policy = dt_policy
        self.nominal_dt = nominal_dt
        self.dt_limits = dt_limits
        self.max_dt = INF if max_dt is None else max_dt
        if starting_output is None:
            self.integral = 0.0
            self.last_out = min(max(feedforward, self.lo), self.hi)
        else:
            self.last_out = min(max(starting_output, self.lo), self.hi)
            self.integral = min(max(self.last_out - feedforward, self.ilo), self.ihi)
        # back-calculation's gap: the command applied at the last step minus the unsaturated one
        self.gap = 0.0
        self.ff_used = feedforward
        self.sat = 0  # +-1 held at an output limit, +-2 at the slew limit
        self.prev_y: float | None = None
        self.prev_sp = 0.0
        self.ds = 0.0
        self.sticky = 0  # set_saturation's direction, kept until changed
        # a track() report not yet used by an update: its direction and applied - last command
        self.track_dir: int | None = None
        self.track_delta = 0.0
        self.hold = False
        self.pending: tuple[float, float, float, float] | None = None  # gains not yet in use
        self.faults = 0
        self.auto = True
        self.manual = self.last_out
        # the command the first sample starts from exactly (starting_output, or a return to
        # automatic mode before any sample)
        self.seed: float | None = None if starting_output is None else self.last_out

    def dead(self, e: float) -> float:
        """The error P and I see: shrunk by the deadband, sign(e) * max(|e| - band, 0)."""
        if not math.isfinite(e) or self.band == 0.0:
            return e
        return math.copysign(max(abs(e) - self.band, 0.0), e)

    def reseed(self, command: float, rest: float) -> float:
        """The integral that gives ``command`` with the other terms ``rest``: at an output limit
        the one nearest to zero that holds it there; not finite: none (keep the integral)."""
        i = command - rest
        if (command >= self.hi and i < 0.0) or (command <= self.lo and i > 0.0):
            i = 0.0
        if not math.isfinite(i):
            return self.integral
        return min(max(i, self.ilo), self.ihi)

    def set_manual_output(self, value: float) -> None:
        self.manual = min(max(value, self.lo), self.hi)

    def set_auto_mode(self, enabled: bool, last_output: float | None = None) -> None:
        if last_output is not None:
            last_output = min(max(last_output, self.lo), self.hi)
        if not enabled:
            if self.auto:
                self.manual = self.last_out if last_output is None else last_output
            elif last_output is not None:
                self.manual = last_output
            self.auto = False
            return
        if self.auto:
            return
        out = self.manual if last_output is None else last_output
        if self.prev_y is None:
            self.seed = out
        else:
            p = self.kp * self.dead(self.emap(self.b * self.prev_sp - self.prev_y))
            self.integral = self.reseed(out, p + self.kd * self.ds + self.ff_used)
        if self.rate is None:  # with a slew limit the command moves on from where it is
            self.last_out = out
        # no tracking correction after the switch, and no report from before it
        self.gap = 0.0
        self.track_dir = None
        self.track_delta = 0.0
        self.auto = True

    def set_saturation(self, direction: int) -> None:
        self.sticky = direction

    def track(self, applied: float) -> None:
        """The command really applied after the last update: one-shot, the latest counts."""
        delta = applied - self.last_out
        if not math.isfinite(delta):
            self.faults += 1
            return
        if self.aw == "none":
            return
        self.track_delta = delta
        self.track_dir = 1 if delta < 0 else -1 if delta > 0 else self.sticky

    def set_hold(self, hold: bool) -> None:
        self.hold = hold

    def set_integral(self, value: float) -> None:
        self.integral = min(max(value, self.ilo), self.ihi)

    def set_output_limits(self, lo: float | None, hi: float | None) -> None:
        self.lo = -INF if lo is None else lo
        self.hi = INF if hi is None else hi
        self.last_out = min(max(self.last_out, self.lo), self.hi)
        self.manual = min(max(self.manual, self.lo), self.hi)
        if self.aw != "none":  # windup the change created is cut back
            self.integral = min(max(self.integral, self.lo - self.ff), self.hi - self.ff)

    def set_tunings(self, kp: float, ki: float, kd: float) -> None:
        """New gains, taken (and the integral re-seeded) at the next update."""
        self.pending = (kp, ki, kd, self.b)

    def tracking_gain(self) -> float:
        if self.ki == 0.0:
            return 0.0
        if self.tt is not None:
            return 1.0 / self.tt
        if self.kd > 0:
            tt = math.sqrt(self.kd / self.ki)
        elif self.kp > 0:
            tt = self.kp / self.ki
        else:
            return 1.0
        return 1.0 / max(tt, 1e-6)

    def retune(self, kp: float, ki: float, kd: float, b: float | None = None) -> None:
        b = self.b if b is None else b
        if self.prev_y is not None and ki != 0.0:
            old = self.kp * self.dead(self.emap(self.b * self.prev_sp - self.prev_y))
            old += self.kd * self.ds
            new = kp * self.dead(self.emap(b * self.prev_sp - self.prev_y)) + kd * self.ds
            if self.sat == 1:  # held at the upper limit: move only as far as holding it needs
                seeded = max(self.integral, self.hi - (new + self.ff_used))
            elif self.sat == -1:
                seeded = min(self.integral, self.lo - (new + self.ff_used))
            else:
                seeded = self.integral + old - new
            if math.isfinite(seeded):  # an overflowed term: no seed
                self.integral = min(max(seeded, self.ilo), self.ihi)
        self.kp, self.ki, self.kd, self.b = kp, ki, kd, b

    def update(
        self,
        sp: float,
        y: float,
        dt: float,
        rate: float | None = None,
        ff: float | None = None,
    ) -> float:
        if self.pending is not None:
            gains, self.pending = self.pending, None
            self.retune(*gains)
        ff = self.ff if ff is None else ff
        if self.reverse:  # the negated loop, in the same output units
            sp, y = -sp, -y
            rate = None if rate is None else -rate
        if not (math.isfinite(dt) and dt > 0):
            self.faults += 1
            return self.last_out
        for v in (sp, y, ff) + (() if rate is None else (rate,)):
            if not math.isfinite(v):
                self.faults += 1
                return self.last_out
        fresh = self.prev_y is None
        # a difference the float range cannot hold (or an error_map that fails on one) is a
        # bad sample too
        diffs = [sp - y]
        if not fresh and not dt > self.max_dt:  # (a stall does not difference)
            if rate is None:
                diffs.append(y - self.prev_y)
            if self.d_on_error:
                diffs.append(sp - self.prev_sp)
        if self.b != 1.0 and self.emap_given:
            diffs.append(self.b * sp - y)
        for x in diffs:
            try:
                ok = math.isfinite(self.emap(x))
            except Exception:
                ok = False
            if not ok:
                self.faults += 1
                return self.last_out
        integrate = True
        ds = self.ds
        slew_dt = dt
        if dt > self.max_dt:
            fresh = True
            integrate = False
            ds = 0.0
            slew_dt = self.max_dt
        if self.policy == "nominal":
            dt = self.nominal_dt
        elif self.policy == "clamped":
            dt = min(max(dt, self.dt_limits[0]), self.dt_limits[1])

        e = self.dead(self.emap(sp - y))
        p = self.kp * (e if self.b == 1.0 else self.dead(self.emap(self.b * sp - y)))

        raw = None
        if fresh:
            ds = 0.0 if rate is None else -rate
        if rate is not None:
            raw = -rate
            if self.d_on_error and not fresh:
                raw += self.emap(sp - self.prev_sp) / dt
        elif not fresh:
            dy = self.emap(y - self.prev_y)
            if self.d_on_error:
                raw = (self.emap(sp - self.prev_sp) - dy) / dt
            else:
                raw = -dy / dt
        if raw is not None:
            if self.fc is None:
                ds = raw
            else:
                alpha = 1.0 - math.exp(-2.0 * math.pi * self.fc * dt)
                ds = ds + alpha * (raw - ds)
        d = self.kd * ds

        lo, hi = self.lo, self.hi
        if self.rate is not None:
            hi = min(hi, self.last_out + self.rate * slew_dt)
            lo = max(lo, self.last_out - self.rate * slew_dt)

        integral = self.integral
        rest = p + d + ff
        sat_dir = self.sticky if self.track_dir is None else self.track_dir
        if integrate and self.auto and not self.hold:
            di = self.ki * e * dt
            if self.aw != "none" and ((sat_dir > 0 and di > 0) or (sat_dir < 0 and di < 0)):
                di = 0.0
            if self.aw == "none":
                integral += di
            elif self.aw == "clamp":
                candidate = integral + di
                if di > 0 and candidate > hi - rest:
                    candidate = max(hi - rest, integral)
                elif di < 0 and candidate < lo - rest:
                    candidate = min(lo - rest, integral)
                integral = candidate
            elif self.aw == "conditional":
                v = rest + integral
                if not ((di > 0 and v >= hi) or (di < 0 and v <= lo)):
                    integral += di
            else:
                corr = (self.gap + self.track_delta) * min(dt * self.tracking_gain(), 1.0)
                if corr < 0:
                    integral = max(integral + corr, min(integral, 0.0))
                elif corr > 0:
                    integral = min(integral + corr, max(integral, 0.0))
                integral += di
            integral = min(max(integral, self.ilo), self.ihi)
        if self.seed is not None:
            integral = self.reseed(self.seed, rest)

        unsat = rest + integral
        if math.isnan(unsat):  # terms overflowed both ways: the error's side
            unsat = math.copysign(INF, e) if e else unsat
        unbounded = (unsat == INF and hi == INF) or (unsat == -INF and lo == -INF)
        if math.isnan(unsat) or (unbounded and self.auto):
            self.faults += 1  # an overflow with no finite bound on its side
            return self.last_out
        out = min(max(unsat, lo), hi)  # an overflowed command saturates like any huge one
        if not self.auto:  # the manual command, reached at the slew limit
            out = min(max(self.manual, lo), hi)
        self.sat = (
            (1 if hi == self.hi else 2)
            if unsat > hi
            else (-1 if lo == self.lo else -2)
            if unsat < lo
            else 0
        )
        self.integral = integral if math.isfinite(integral) else self.integral
        self.prev_y = y
        self.prev_sp = sp
        self.ds = ds if math.isfinite(ds) else self.ds
        self.ff_used = ff
        self.gap = out - unsat if math.isfinite(unsat) else 0.0
        self.last_out = out
        self.track_dir = None
        self.track_delta = 0.0
        self.seed = None
        return out
