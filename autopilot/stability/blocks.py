"""The extended-L1 loop assembled from its named blocks, broken at the plant input (section III.B).

The loop transfer function is not typed in as eq. (5); it is computed by python-control's
``interconnect`` from the blocks of Fig. 1/Fig. 2, each one a line of the paper:

    plant        ẋ = A x + b u_in                      outputs η = x and the rate (first row of ẋ)
    predictor    x̂̇ = A_m x̂ + b (v + θ̂)              (eq. 2 / eq. 11 structure)
    error        x̃ = x̂ − x
    adaptation   θ̂ = −(Γ/s) pᵀ x̃                      (eq. 3 with the dot restored, ERRATA 1)
    low-pass     u_a = −C(s) θ̂                         (eq. 4 / eq. 13 with r = 0)
    state f.b.   u_m = −k_mᵀ η                         (eq. 13; zero for the example of III.A)
    PID          u_PID = −(Kp + Ki/s) e − Kd F(s) ė     (eq. 4, e = x₁ − r, r = 0)
    control law  u = u_a + u_m + u_PID,  v = u − u_m    (the predictor sees what reached the plant)

The loop is broken at the plant input: ``u_in`` is the plant's input, ``u`` the controller's output,
and the predictor is fed the controller's output (ERRATA 3). With negative-feedback convention the
loop transfer function is L(s) = −u(s)/u_in(s); the closed loop is stable iff 1 + L has no
right-half-plane zeros. For the example of section III.A this yields eq. (5), and eq. (6) without
the PID (tests check both against the formulas).
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class LoopStructure:
    """Everything that defines the continuous-time loop of one extended-L1 design.

    ``plant_a``/``plant_b`` are the true (here: nominal) plant, ``predictor_a``/``predictor_b`` the
    predictor's A_m and b, ``adapt_p`` the direction pᵀ of the predictor error that drives the
    adaptation (p = P b for eq. 11, 1 for the scalar example), ``lowpass`` C(s) as (num, den).
    ``d_filter_wc`` is the derivative filter F(s) = ω/(s + ω) in rad/s, or None for a pure
    derivative (taken from the plant's rate output, so the loop stays proper).
    ``l1`` and ``pid`` select the terms of the control law (CTL_TYPE).
    """

    plant_a: np.ndarray
    plant_b: np.ndarray
    predictor_a: np.ndarray
    predictor_b: np.ndarray
    adapt_p: np.ndarray
    gamma: float
    lowpass: tuple[tuple[float, ...], tuple[float, ...]]
    k_m: np.ndarray
    kp: float
    ki: float
    kd: float
    d_filter_wc: float | None
    l1: bool = True
    pid: bool = True

    @property
    def order(self) -> int:
        return int(np.asarray(self.plant_a).shape[0])


def _vec(name: str, n: int) -> list[str]:
    return [f"{name}[{i}]" for i in range(n)]


def _mat(a: ArrayLike, rows: int, cols: int) -> np.ndarray:
    return np.asarray(a, dtype=float).reshape(rows, cols)


def plant_block(s: LoopStructure) -> ct.StateSpace:
    """ẋ = A x + b u_in, outputs η = x and rate = (A x + b u_in)₁ (the derivative the PID acts on)."""
    n = s.order
    a, b = _mat(s.plant_a, n, n), _mat(s.plant_b, n, 1)
    c = np.vstack([np.eye(n), a[:1, :]])
    d = np.vstack([np.zeros((n, 1)), b[:1, :]])
    return ct.ss(a, b, c, d, inputs=["u_in"], outputs=[*_vec("eta", n), "rate"], name="plant")


def predictor_block(s: LoopStructure) -> ct.StateSpace:
    """x̂̇ = A_m x̂ + b (v + θ̂): the state predictor (eq. 2; eq. 11 without the θ‖η‖ term)."""
    n = s.order
    b = _mat(s.predictor_b, n, 1)
    return ct.ss(_mat(s.predictor_a, n, n), np.hstack([b, b]), np.eye(n), np.zeros((n, 2)),
                 inputs=["v", "theta_hat"], outputs=_vec("eta_hat", n), name="predictor")


def adaptation_block(s: LoopStructure) -> ct.StateSpace:
    """θ̂̇ = −Γ pᵀ x̃: the integral adaptation law (eq. 3, ERRATA 1), i.e. the block Γ/s."""
    n = s.order
    p = _mat(s.adapt_p, 1, n)
    return ct.ss(np.zeros((1, 1)), -s.gamma * p, np.ones((1, 1)), np.zeros((1, n)),
                 inputs=_vec("eta_tilde", n), outputs=["theta_hat"], name="adaptation")


def lowpass_block(s: LoopStructure) -> ct.StateSpace:
    """C(s) acting on θ̂; its output is subtracted in the control law (eq. 4: u_a = −C(s)(θ̂ − r))."""
    num, den = s.lowpass
    return ct.ss(ct.tf(list(num), list(den)), inputs=["theta_hat"], outputs=["theta_f"], name="lowpass")


def state_feedback_block(s: LoopStructure) -> ct.StateSpace:
    """u_m = −k_mᵀ η (eq. 13): places the plant's poles at A_m."""
    n = s.order
    return ct.ss([], [], [], -_mat(s.k_m, 1, n), inputs=_vec("eta", n), outputs=["u_m"], name="state_feedback")


def pid_block(s: LoopStructure) -> ct.StateSpace:
    """u_PID = −Kp e − Ki ∫e − Kd F(s) ė with e = η₁ (r = 0) and ė the plant's rate (eq. 4's sign)."""
    # States: ∫e (only when Ki ≠ 0: an unobservable integrator would be a fake pole at s = 0), and the
    # derivative filter's output when there is a filter.
    rows_a, rows_b, cols_c = [], [], []
    if s.ki != 0.0:
        rows_a.append(0.0)
        rows_b.append([1.0, 0.0])
        cols_c.append(-s.ki)
    if s.d_filter_wc is None:
        d = np.array([[-s.kp, -s.kd]])
    else:
        w = float(s.d_filter_wc)
        rows_a.append(-w)
        rows_b.append([0.0, w])
        cols_c.append(-s.kd)
        d = np.array([[-s.kp, 0.0]])
    a = np.diag(rows_a) if rows_a else np.zeros((0, 0))
    b = np.array(rows_b) if rows_b else np.zeros((0, 2))
    c = np.array([cols_c]) if cols_c else np.zeros((1, 0))
    return ct.ss(a, b, c, d, inputs=["eta[0]", "rate"], outputs=["u_pid"], name="pid")


def broken_loop(s: LoopStructure) -> ct.StateSpace:
    """L(s) = −u/u_in with the loop cut at the plant input, assembled by ``ct.interconnect``.

    Only the terms selected by ``s.l1``/``s.pid`` are connected (CTL_TYPE 0, 1, 2), so the result
    carries no dynamics that cannot reach the loop.
    """
    n = s.order
    blocks: list[ct.InputOutputSystem] = [plant_block(s)]
    terms: list[str] = []
    predictor_terms: list[str] = []
    if s.l1:
        blocks += [
            predictor_block(s),
            ct.summing_junction(inputs=["eta_hat", "-eta"], output="eta_tilde", dimension=n, name="error"),
            adaptation_block(s),
            lowpass_block(s),
            ct.summing_junction(inputs=["-theta_f"], output="u_a", name="u_a"),
            state_feedback_block(s),
        ]
        terms += ["u_a", "u_m"]
        predictor_terms.append("u_a")
    if s.pid:
        blocks.append(pid_block(s))
        terms.append("u_pid")
        predictor_terms.append("u_pid")
    if not terms:
        raise ValueError("the control law has no terms: enable the L1 part, the PID, or both")
    blocks.append(ct.summing_junction(inputs=terms, output="u", name="control_law"))
    if s.l1:
        # v = u − u_m: the predictor's input is the part of the command beyond the state feedback.
        blocks.append(ct.summing_junction(inputs=predictor_terms, output="v", name="predictor_input"))
    g = ct.interconnect(blocks, inplist=["u_in"], outlist=["u"], name="G", check_unused=False)
    return ct.ss(-1.0 * g, name="L")
