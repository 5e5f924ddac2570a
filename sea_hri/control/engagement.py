"""Time shaping of the weight factor and safe re-engagement (beyond the paper).

Two problems of the printed law (``docs/equations.md``, "Where sea-hri differs from the printed law"):

* **``w'`` blows up.** ``q''_r`` needs ``w'``; on the paper's 4 ms force ramp ``w`` crosses
  its band in 0.3 ms (``w' ~ 10⁴ /s``). :class:`WeightShaper` passes the weight (10) through
  a critically damped second-order filter
  ``w_s'' = ω² (w − w_s) − 2ω w_s'``, integrated *exactly* over each control period (input
  held), so its state gives ``w_s`` and an exact, bounded ``w_s'`` (``|w_s'| ≤ ω/e`` for a
  unit step from rest). ``ω`` is one value when the weight falls and another when it rises.
  The output is clamped to [0, 1] (a clamp only acts after an overshoot, which a critically
  damped filter from rest does not have).

  Two shaped weights are used (the controller's ``w`` and ``w_ref``): the weight of the
  feedback ``w K_q s_q`` in (15) falls fast (``omega_down``, 160 rad/s: below 1 % 43 ms after
  the push, the yield), the weight of the reference ``q'_r`` in (12) falls slower
  (``omega_reference_down``, 20 rad/s: below 1 % after 0.33 s). Why: the exact ``q''_r``
  contains ``w_ref' J⁺ u ≈ w_ref' q'``; dropping ``q'_r`` from the path speed to 0 in 40 ms
  makes ``θ_d`` dip by 0.2 rad in a few ms on the two-link arm, and the motor torque hit the
  500 N·m limit at the push (observer error 0.24 rad). With the slower reference weight the
  stiffness is still gone in 43 ms while the reference momentum fades over 0.3 s; the push
  then peaks at 24 N·m. The analysis allows it: (20) holds for any reference ``q_r`` with
  an exact ``q''_r`` and any weight in ``w K_q`` (in [0, 1]).
* **Re-engagement is a step.** When the human lets go far from the path, ``w`` returning to
  1 makes the reference ``q'_r`` jump by ``α_q J⁺ Δx`` (0.3–0.8 m off the path) and the
  motor torque peaks at kN·m. :class:`ReferenceOffset` re-plans the reference:
  ``x_ref = x_d + o`` with an offset ``o(t)`` that

  - **captures** the arm while the human is in charge (raw ``w < capture_below_w``, 0.5) or
    the robot is not yet fully re-engaged (``w_s < return_start_w``): ``o`` tracks
    ``e = x − x_d`` through the third-order filter
    ``o''' = ω_c³ (e − o) + 3 ω_c² (e' − o') − 3 ω_c o''`` (triple pole at ``−ω_c``;
    ``e' = J q' − x_d'`` measured, fed forward, so a constant-velocity ``e`` is tracked without
    lag and a constant acceleration with a lag ``3 e''/ω_c²``), so no error accumulates and, as
    ``w_s`` rises, the robot first only damps the arm's motion. ``o''`` is a state of the
    filter: it is continuous when the capture starts, so ``q''_r`` and ``θ_d`` do not step. A
    light touch (raw ``w`` above ``capture_below_w``) does not capture: while capturing,
    ``x_ref'' ≈ x''`` within the filter's bandwidth and the model term ``M^ q''_r`` feeds the
    arm's own acceleration back with a gain ``w_r (M^/M)(K/K^)``, which must stay below 1. It
    can exceed 1 at the start of a push (inertias over-estimated, ``w_r`` still near 1: the
    reference weight falls over 0.3 s), so the capture starts at a lower bandwidth ``ω_p``
    and reaches ``ω_c`` as ``w_r`` falls: ``ω = ω_p + (ω_c − ω_p)(1 − w_r)``. At a release
    (``w_r`` rising) it runs at ``ω_c``: a slow capture there lags the arm, and the lagged
    acceleration fed back as ``w_r`` rises made the Panda's release chatter (docs/robustness.md);
  - then **returns** to the path: ``x_ref = (1 − s) A + s x_d`` with the blend
    ``s = 10τ³ − 15τ⁴ + 6τ⁵``, ``τ = (t − t0)/T``, ``T = max(T_min, 1.875 d / v_max,
    √(5.77 d / a_max))``, ``d = ‖o‖``, and ``A`` the arm's captured state brought to rest by a
    critically damped stop (``omega_stop_rad_s``): C² at both ends, and ``x_ref`` stays between
    the anchor and the path (a decaying offset added to the moving path would carry the
    reference along the path's motion, out of the workspace from an arm left near its edge);
  - is **0** once the return is over (plain tracking of ``x_d``).

  ``o, o', o''`` are known exactly, so ``x_ref' = x_d' + o'`` and ``x_ref'' = x_d'' + o''``
  enter ``q''_r`` exactly. A new push during the return switches back to capture with a
  continuous state.

Why stability is kept: the analysis (20)-(62) of the paper holds for any bounded reference
``x_ref`` with bounded ``x_ref', x_ref''`` and any ``w(t) ∈ [0, 1]`` with ``q''_r`` the exact
time derivative of ``q'_r`` (``w`` enters ``P`` only through ``w K_q ≥ 0``): ``o`` and
``w_s`` are such signals, smooth (C¹ in ``o'`` and C¹ in ``w_s``) and bounded. The capture's
bandwidth varying between ``ω_p`` and ``ω_c`` changes only the jerk ``o'''``: ``o, o', o''`` stay states
of the filter, continuous, and bounded for bounded ``e, e'``: the bandwidth moves only while ``w_r``
falls (a finite time, over which a linear filter with bounded coefficients stays bounded), and is the
fixed stable filter at ``ω_c`` before and after. So the same argument holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.errors import ConfigError
from ..core.validation import positive

CAPTURE, RETURN, ENGAGED = "capture", "return", "engaged"


@dataclass(frozen=True)
class EngagementConfig:
    """Parameters of the weight shaping and of the re-engagement (SI, task units).

    Attributes:
        omega_down_rad_s: Bandwidth of the falling weight of the feedback ``w K_q s_q``
            (the yield) [rad/s].
        omega_reference_down_rad_s: Bandwidth of the falling weight of the reference
            ``q'_r`` [rad/s] (ignored, = ``omega_down_rad_s``, when safe re-engagement is off).
        omega_up_rad_s: Bandwidth of the rising weight (re-engagement) [rad/s]; ignored
            (= ``omega_down_rad_s``) when safe re-engagement is off.
        omega_capture_rad_s: Bandwidth ``ω_c`` of the capture of the arm by the offset [rad/s], once the
            human is in charge and at a release.
        omega_capture_push_rad_s: Bandwidth ``ω_p`` of the capture at the start of a push [rad/s] (None:
            ``ω_c`` throughout). Unless the reference weight rises (``w_r' > 0``) the capture runs at
            ``ω_p + (ω_c − ω_p)(1 − w_r)``: ``ω_p`` while ``w_r`` is near 1, where the feedback gain
            ``w_r (M^/M)(K/K^)`` of the captured acceleration can exceed 1, ``ω_c`` once it is near 0; at
            ``ω_c`` while ``w_r`` rises (a release: a slow capture there lags the arm). With the V-A gains
            and ``K_q = 8`` under sensor effects, 5 rad/s takes the push step from 150 % estimates from
            22.5 to 9.6 N·m (docs/robustness.md).
        capture_below_w: Raw weight (10) below which the human is taken to be in charge and the
            offset captures the arm, in (0, 1]. Above it (a light touch, or nobody) the
            reference is not re-planned onto the arm.
        return_start_w: ``w_s`` above which the offset starts returning to 0, in (0, 1].
        omega_stop_rad_s: Bandwidth of the critically damped stop of the anchor of the return
            (the captured motion brought to rest) [rad/s].
        v_return_max: Return speed bound [task unit/s] (m/s for positions).
        a_return_max: Return acceleration bound [task unit/s²].
        T_return_min_s: Shortest return [s].
        at_start: Treat the start as a re-engagement (return from the initial error).
    """

    omega_down_rad_s: float = 160.0
    omega_reference_down_rad_s: float = 20.0
    omega_up_rad_s: float = 5.0
    omega_capture_rad_s: float = 20.0
    omega_capture_push_rad_s: float | None = 5.0
    capture_below_w: float = 0.5
    return_start_w: float = 0.95
    omega_stop_rad_s: float = 5.0
    v_return_max: float = 0.25
    a_return_max: float = 0.5
    T_return_min_s: float = 0.5
    at_start: bool = True

    def __post_init__(self) -> None:
        for name in (
            "omega_down_rad_s",
            "omega_reference_down_rad_s",
            "omega_up_rad_s",
            "omega_capture_rad_s",
            "omega_stop_rad_s",
            "v_return_max",
            "a_return_max",
            "T_return_min_s",
        ):
            positive(f"engagement {name}", getattr(self, name))
        if self.omega_capture_push_rad_s is not None:
            positive("engagement omega_capture_push_rad_s", self.omega_capture_push_rad_s)
        for name in ("capture_below_w", "return_start_w"):
            if not (0.0 < getattr(self, name) <= 1.0):
                raise ConfigError(f"engagement {name} = {getattr(self, name)!r} must be in (0, 1]")


def critically_damped_step(x: float, v: float, target: float, omega: float, dt: float) -> tuple[float, float]:
    """Exact solution over ``dt`` of ``x'' = ω²(target − x) − 2ω x'`` (target held).

    With ``e = x − target``: ``e(t) = (e₀ + (v₀ + ω e₀) t) e^{−ωt}``,
    ``e'(t) = (v₀ − ω (v₀ + ω e₀) t) e^{−ωt}``.
    """
    e = x - target
    c = v + omega * e
    decay = math.exp(-omega * dt)
    return target + (e + c * dt) * decay, (v - omega * c * dt) * decay


class WeightShaper:
    """Critically damped second-order shaping of the weight factor (see the module docstring).

    Args:
        omega_down, omega_up: Bandwidths for a falling / rising weight [rad/s].
        dt: Control period [s].
    """

    def __init__(self, omega_down: float, omega_up: float, dt: float) -> None:
        self.omega_down = float(omega_down)
        self.omega_up = float(omega_up)
        self.dt = float(dt)
        self.w = 1.0
        self.dw = 0.0
        self._decay_down = math.exp(-self.omega_down * self.dt)
        self._decay_up = math.exp(-self.omega_up * self.dt)

    def reset(self, w: float) -> None:
        """Start at rest at ``w``."""
        self.w = float(min(1.0, max(0.0, w)))
        self.dw = 0.0

    def update(self, w_raw: float) -> tuple[float, float]:
        """Return ``(w_s, w_s')`` [1, 1/s] at the current sample, then advance one period
        towards ``w_raw`` (so ``w_s`` responds one sample after the raw weight)."""
        w_out, dw_out = self.w, self.dw
        if w_raw == w_out and dw_out == 0.0:  # at rest on the target: a fixed point of the step
            return w_out, dw_out
        # critically_damped_step(w_out, dw_out, w_raw, omega, dt), with e^{−ω Δt} precomputed
        if w_raw < w_out:
            omega, decay = self.omega_down, self._decay_down
        else:
            omega, decay = self.omega_up, self._decay_up
        dt = self.dt
        e = w_out - w_raw
        c = dw_out + omega * e
        w, dw = w_raw + (e + c * dt) * decay, (dw_out - omega * c * dt) * decay
        if w >= 1.0:
            w, dw = 1.0, min(dw, 0.0)
        elif w <= 0.0:
            w, dw = 0.0, max(dw, 0.0)
        self.w, self.dw = w, dw
        return w_out, dw_out


class ReferenceOffset:
    """The re-planned reference offset ``o(t)`` (see the module docstring).

    Args:
        m: Task dimension.
        config: :class:`EngagementConfig`.
        dt: Control period [s].
    """

    #: Largest ``ω dt`` of the capture filter: its semi-implicit Euler step of the triple pole diverges above ~0.55.
    MAX_OMEGA_DT = 0.4

    def __init__(self, m: int, config: EngagementConfig, dt: float) -> None:
        self.m = m
        self.config = config
        self.dt = float(dt)
        for name in ("omega_capture_rad_s", "omega_capture_push_rad_s"):
            omega = getattr(config, name)
            if omega is not None and omega * self.dt > self.MAX_OMEGA_DT:
                raise ConfigError(
                    f"engagement {name} = {omega!r} rad/s is too fast for the control period {self.dt!r} s: the "
                    f"capture filter needs omega·dt <= {self.MAX_OMEGA_DT} "
                    f"(at most {self.MAX_OMEGA_DT / self.dt:g} rad/s)"
                )
        self.mode = ENGAGED
        self._t0 = 0.0
        self.T = 0.0
        self._tmp = np.zeros(m)
        self._tmp2 = np.zeros(m)
        self._out = np.zeros((3, m))  # rows o, o', o'' as returned while capturing
        self.out_o, self.out_do, self.out_ddo = self._out
        self._odd = np.zeros((3, m))  # rows o, o', o'' (the public arrays are views)
        self.o, self.do, self.ddo = self._odd[0], self._odd[1], self._odd[2]
        self._zero_path = (np.zeros(m), np.zeros(m), np.zeros(m))
        self._stop = np.zeros(m)
        self._c1 = np.zeros(m)
        self._c2 = np.zeros(m)
        # the return's buffers: rows A, A', A'' of the anchor, then the gaps to the path
        self._anchor3 = np.zeros((3, m))
        self._path3 = np.zeros((3, m))
        # Python floats as numpy operands cost a scalar conversion each (~1 µs): 0-d arrays instead
        self._wc3, self._3wc2, self._3wc = np.zeros(()), np.zeros(()), np.zeros(())
        self._omega = math.nan  # the bandwidth the coefficients hold [rad/s]
        self._set_bandwidth(config.omega_capture_rad_s)
        self._dt0 = np.array(self.dt)
        self._k = np.zeros(5)  # 0-d views filled per step (scalars of the return)
        self._k0, self._k1, self._k2, self._k3, self._k4 = (self._k[i : i + 1].reshape(()) for i in range(5))

    def _set_bandwidth(self, wc: float) -> None:
        """The capture filter's coefficients ``ω³, 3ω², 3ω`` for the bandwidth ``wc`` [rad/s] (kept when unchanged)."""
        if wc == self._omega:
            return
        self._omega = wc
        self._wc3[...] = wc * wc * wc
        self._3wc2[...] = 3.0 * wc * wc
        self._3wc[...] = 3.0 * wc

    def reset(
        self,
        t: float,
        e: np.ndarray,
        de: np.ndarray,
        human_present: bool,
        path: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> None:
        """Start: capture ``(e, e')`` and return from there (``at_start``), or start engaged.

        ``path``: ``(x_d, x_d', x_d'')`` at ``t`` (default zero), as in :meth:`update`.
        """
        self.ddo[:] = 0.0
        if self.config.at_start or human_present:
            self.o[:] = e
            self.do[:] = de
            if human_present:
                self.mode = CAPTURE
            else:
                self._start_return(t, path)
        else:
            self.o[:] = 0.0
            self.do[:] = 0.0
            self.mode = ENGAGED

    def _start_return(self, t: float, path: tuple[np.ndarray, np.ndarray, np.ndarray] | None) -> None:
        cfg = self.config
        d = float(np.sqrt(np.dot(self.o, self.o)))
        T = max(cfg.T_return_min_s, 1.875 * d / cfg.v_return_max, math.sqrt(5.7735 * d / cfg.a_return_max))
        self.T = T
        self._t0 = t
        x_d, dx_d, ddx_d = self._zero_path if path is None else path
        # the anchor A: the arm's state (x_d + o, ...) brought to rest by a critically damped stop
        w = cfg.omega_stop_rad_s
        x0, v0, a0 = x_d + self.o, dx_d + self.do, ddx_d + self.ddo
        x_stop = x0 + (2.0 * w * v0 + a0) / (w * w)
        self._stop = x_stop
        self._c1 = x0 - x_stop
        self._c2 = v0 + w * self._c1
        self.mode = RETURN

    def _anchor_rows(self, dt: float) -> np.ndarray:
        """:meth:`_anchor` as the rows of an owned (3, m) array, the same operations into buffers."""
        w = self.config.omega_stop_rad_s
        decay = math.exp(-w * dt)
        k = self._k
        k[0], k[1], k[2], k[3], k[4] = dt, w, w * w, 2.0 * w, decay
        rows, tmp = self._anchor3, self._tmp
        lin = np.multiply(self._c2, self._k0, rows[0])
        lin += self._c1  # c1 + c2 dt
        np.subtract(self._c2, np.multiply(lin, self._k1, tmp), rows[1])  # c2 − w lin
        np.multiply(lin, self._k2, rows[2])
        rows[2] -= np.multiply(self._c2, self._k3, tmp)  # w² lin − 2w c2
        rows *= self._k4  # (...) e^{−ω dt}
        rows[0] += self._stop  # A = x_stop + lin e^{−ω dt}
        return rows

    def _anchor(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A, A', A'')`` at ``dt`` after the start of the return: ``A = x_stop + (c1 + c2 dt) e^{−ω dt}``."""
        w = self.config.omega_stop_rad_s
        decay = math.exp(-w * dt)
        lin = self._c1 + self._c2 * dt
        A = self._stop + lin * decay
        dA = (self._c2 - w * lin) * decay
        ddA = (w * w * lin - 2.0 * w * self._c2) * decay
        return A, dA, ddA

    def update(
        self,
        t: float,
        e: np.ndarray,
        de: np.ndarray,
        human_present: bool,
        w_s: float,
        path: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
        w_ref: tuple[float, float] = (0.0, 0.0),
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return ``(o, o', o'')`` at time ``t`` (arrays owned by this object), then advance.

        Args:
            t: Time [s] of the current sample. e: ``x − x_d`` (m,). de: ``x' − x_d'`` (m,).
            human_present: The human is in charge (raw weight below ``capture_below_w``).
            w_s: Shaped weight at this sample.
            path: ``(x_d, x_d', x_d'')`` at ``t`` (default zero: ``o`` is then the reference itself).
            w_ref: ``(w_r, w_r')``, the reference weight and its rate [1, 1/s] (used with
                ``omega_capture_push_rad_s``).
        """
        cfg = self.config
        if human_present:
            self.mode = CAPTURE
        elif self.mode == CAPTURE and w_s >= cfg.return_start_w:
            self._start_return(t, path)
        if self.mode == RETURN and t - self._t0 >= self.T:
            self.o[:] = 0.0
            self.do[:] = 0.0
            self.ddo[:] = 0.0
            self.mode = ENGAGED
        if self.mode == CAPTURE:
            wp = cfg.omega_capture_push_rad_s
            if wp is not None:
                w_r, dw_r = w_ref
                wc = cfg.omega_capture_rad_s
                self._set_bandwidth(wc if dw_r > 0.0 else wp + (wc - wp) * (1.0 - w_r))
            # jerk o''' = wc^3 (e - o) + 3 wc^2 (e' - o') - 3 wc o'' (a triple pole at -wc; o'' is a
            # state, so it is continuous when the capture starts); semi-implicit Euler to t + dt
            # (the same operations as written out in numpy with temporaries, into buffers)
            self._out[...] = self._odd
            jerk = np.subtract(e, self.o, self._tmp)
            jerk *= self._wc3  # wc^3 (e − o)
            t2 = np.subtract(de, self.do, self._tmp2)
            t2 *= self._3wc2
            jerk += t2  # + 3 wc^2 (e' − o')
            jerk -= np.multiply(self.ddo, self._3wc, t2)  # − 3 wc o''
            dt0 = self._dt0
            self.ddo += np.multiply(jerk, dt0, t2)
            self.do += np.multiply(self.ddo, dt0, t2)
            self.o += np.multiply(self.do, dt0, t2)
            return self.out_o, self.out_do, self.out_ddo
        if self.mode == RETURN:
            # x_ref = (1 − s) A + s x_d, i.e. o = (1 − s)(A − x_d), s = 10τ³ − 15τ⁴ + 6τ⁵, τ = (t − t0)/T
            T = self.T
            tau = (t - self._t0) / T
            t2 = tau * tau
            s = t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2)
            ds = 30.0 * t2 * (1.0 - tau) ** 2 / T
            dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (T * T)
            # gap = (A, A', A'') − (x_d, x_d', x_d''), then o = (1 − s) gap, o' = (1 − s) gap' − s' gap,
            # o'' = (1 − s) gap'' − 2 s' gap' − s'' gap: the same operations as elementwise numpy
            # expressions with temporaries, written into buffers with 0-d operands
            gaps = self._anchor_rows(t - self._t0)
            path3 = self._path3
            path3[0], path3[1], path3[2] = self._zero_path if path is None else path
            gaps -= path3
            gap, dgap = gaps[0], gaps[1]
            k = self._k
            k[0], k[1], k[2], k[3] = 1.0 - s, ds, 2.0 * ds, dds
            odd, tmp = self._odd, self._tmp
            np.multiply(gaps, self._k0, odd)
            self.do -= np.multiply(gap, self._k1, tmp)
            self.ddo -= np.multiply(dgap, self._k2, tmp)
            self.ddo -= np.multiply(gap, self._k3, tmp)
        return self.o, self.do, self.ddo
