"""The ``ode`` backend of tri-rotor swarms (Chapter 5): a sampled controller over the nonlinear model.

Each step of ``scenario.step`` every UAV computes the protocol (5.51) on its
observer's estimates (5.52), the robust linearising input (5.28) on its own
state, and the actuators: motor speeds clipped at the speed limit and servo
angles delayed by ``uav.servo_delay``. The inputs are held over the step while
RK4 moves the nonlinear models (5.1)-(5.4) and the observers.

The true UAVs (``plant``) may differ from the model the controller is designed
on (``uav``); the wind (its mean and gusts, drawn once per step and held over
it) acts through a linear drag, and a payload makes every UAV heavier from its
time on (at the first step that starts there). With the disturbance observer
(our extension) each UAV applies v - M_0^{-1} d_hat and moves d_hat with its observer.

A step is two compiled calls (:func:`platoon.vehicles.trirotor_kernel.control`
and :func:`~platoon.vehicles.trirotor_kernel.advance`); the servos' queue,
the records and the random draws, in their order, stay here.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from platoon.apps.swarm.plots import swarm_plots
from platoon.apps.swarm.problem import SwarmProblem, design_summary, plant_record
from platoon.backends.toolkit import divergence, sample_stride
from platoon.core.integrate import Progress
from platoon.core.metrics import settling_time
from platoon.errors import RunStopped
from platoon.results import RunResult, Trajectory, figure_lines
from platoon.statuses import RunStatus
from platoon.vehicles.trirotor import Fleet, rpm
from platoon.vehicles.trirotor_kernel import advance, control

OFFSET_BLOCK = 1000  # steps


def simulate(pr: SwarmProblem, progress: Progress | None = None) -> RunResult:
    """Fly an assembled swarm and report formation, attitude, actuator and observer figures."""
    sc = pr.scenario
    uav, g = pr.uav, pr.gains
    law = uav.law  # compiled: numpy's cost on six UAVs' few numbers would be its call overhead
    A, B, C = pr.A, pr.B, pr.C
    n_uav, h = len(sc.uavs), sc.step
    rng = np.random.default_rng(sc.seed)
    noise_rng = np.random.default_rng(sc.noise.seed)
    x0 = np.asarray(sc.leader_state, float)
    X = np.zeros((n_uav, 12))
    X[:, 9:12] = x0[9:12] + rng.uniform(-sc.start_box, sc.start_box, (n_uav, 3))  # at rest, level
    X[:, 8] = pr.offsets(0.0)[0][:, 8]  # each UAV starts facing the centre of the formation
    X_hat = law.phi_r(X)
    X_hat[:, 9:12] += sc.observer_offset  # the observers start off by this much in position
    hover = uav.hover_input
    alpha_hover = np.arctan2(hover[:3], hover[3:])
    delay_steps = round(sc.plant_servo_delay / h)
    # The motor commands wait as long as the servos answer late, so that every force and torque
    # combination of Eq. (5.28) arrives whole, 10 ms late, instead of torn between its two actuators.
    hover_cmd = np.hstack(
        [np.tile(np.hypot(hover[:3], hover[3:]) ** 0.5, (n_uav, 1)), np.tile(alpha_hover, (n_uav, 1))]
    )
    servo_queue: deque[np.ndarray] = deque(hover_cmd.copy() for _ in range(delay_steps))
    omega_max = np.inf if sc.uav.max_rpm is None else sc.uav.max_rpm * 2 * np.pi / 60.0
    threshold = sc.divergence_threshold
    n_steps = round(sc.duration / h)
    every = sample_stride(h, sc.record_interval)
    rec_t, rec_X, rec_err, rec_rpm = [], [], [], []
    saturated = 0
    status, message = RunStatus.SUCCEEDED, ""
    gamma_rows = pr.B_tilde @ A
    # The model itself, when the true UAVs are the model in still air: a fleet of it without drag.
    fleet = Fleet((uav,) * n_uav) if pr.fleet is None else pr.fleet
    wind = np.asarray(sc.disturbance.wind.mean, float)
    payload = sc.disturbance.payload
    gust_spec, gust = sc.disturbance.wind.gust, np.zeros(3)
    if gust_spec is not None:
        gust_rng = np.random.default_rng(gust_spec.seed)
        decay = np.exp(-h / gust_spec.tau)  # the Gauss-Markov process sampled exactly at the step
        gust = gust_spec.intensity * gust_rng.standard_normal(3)  # drawn from its stationary law
    d_hat = np.zeros((n_uav, C.shape[0]))  # the disturbance estimates of our extension
    observer = A, B, C, g.F, np.zeros((0, C.shape[0])) if g.F_d is None else g.F_d, g.c
    # Without the disturbance observer d_hat stays zero, and v - R d_hat is v to the bit.
    R = uav.design["R"]
    no_noise = np.zeros((C.shape[0], n_uav)), np.zeros((n_uav, A.shape[0]))
    times = np.arange(n_steps + 1) * h
    t = 0.0
    for k in range(n_steps + 1):
        t = k * h
        if k % OFFSET_BLOCK == 0:  # one numpy pass for a block of steps' offsets, not a dozen calls a step
            offsets, offset_rates = pr.offsets(times[k : k + OFFSET_BLOCK])
        off, off_dot = offsets[k % OFFSET_BLOCK], offset_rates[k % OFFSET_BLOCK]
        if k % every == 0 or k == n_steps:
            rec_t.append(t)
            rec_X.append(X.copy())
            rec_err.append(np.linalg.norm(law.phi_r(X) - X_hat, axis=1))
            # A state gone non-finite is the flight envelope's to report, below; this is a swarm flying away.
            away = np.linalg.norm(X[:, 9:12] - x0[9:12] - off[:, 9:12], axis=1)
            why = np.isfinite(away).all() and divergence(
                t, away, sc.uavs, threshold, quantity="formation error", unit="m", field="divergence_threshold"
            )
            if why:
                status, message = RunStatus.DIVERGED, why
                break
            if progress is not None:
                try:
                    progress(t)
                except RunStopped as exc:
                    status, message = RunStatus.CANCELLED, str(exc)
                    break
        if k == n_steps:
            break
        l1, l2 = pr.blocks_at(t)
        inside, xr, v, command, clipped = control(
            X, X_hat, d_hat, off, off_dot, l1, l2, x0, g.K, g.c, pr.B_tilde, gamma_rows, R, law.args, omega_max
        )
        if not inside:
            status, message = RunStatus.DIVERGED, f"diverged at t = {t:.6g} s: a UAV left the flight envelope"
            break
        saturated += clipped
        servo_queue.append(command)
        y_noise, w_proc = no_noise
        if sc.noise.measurement_std:
            y_noise = sc.noise.measurement_std * noise_rng.standard_normal(y_noise.shape)
        if sc.noise.process_std:
            w_proc = sc.noise.process_std * noise_rng.standard_normal(X_hat.shape) / np.sqrt(h)
        if payload is not None and t >= payload.t and fleet is pr.fleet:
            fleet = fleet.with_payload(payload.mass)
        # Eq. (5.52): the observer's input, correction and noise are held over the step like u. It predicts
        # with v, the input the UAV received plus the disturbance it estimates.
        X, X_hat, d_hat, fastest = advance(
            X, X_hat, d_hat, xr, v, servo_queue.popleft(), y_noise, w_proc, wind + gust, h, fleet.arrays.args, observer
        )
        rec_rpm.append(rpm(fastest))
        if gust_spec is not None:
            gust = decay * gust + gust_spec.intensity * np.sqrt(1 - decay**2) * gust_rng.standard_normal(3)
    t_arr = np.array(rec_t)
    Xs = np.array(rec_X)
    off, _ = pr.offsets(t_arr)
    pos_err = np.linalg.norm(Xs[..., 9:12] - x0[9:12] - off[..., 9:12], axis=-1)
    att_err = np.abs(_wrap(Xs[..., 6:9] - x0[6:9] - off[..., 6:9])).max(axis=-1)
    obs_err = np.array(rec_err)
    both = np.hstack([pos_err / sc.settle_position_m, att_err / sc.settle_attitude_rad])
    below = obs_err.max(axis=1) < 0.01 * obs_err[0].max()
    metrics = {
        "t_end_s": float(t_arr[-1]),
        "final_max_formation_error_m": float(pos_err[-1].max()),
        "final_max_attitude_error_rad": float(att_err[-1].max()),
        "max_motor_speed_rpm": float(max(rec_rpm, default=0.0)),
        "saturated_fraction": saturated / max(1, 3 * n_uav * len(rec_rpm)),
        "settling_time_s": settling_time(t_arr, both, 1.0),
        "settle_position_m": sc.settle_position_m,
        "settle_attitude_rad": sc.settle_attitude_rad,
        "observer_error_initial": float(obs_err[0].max()),
        "observer_error_final": float(obs_err[-1].max()),
        "observer_error_1pct_s": float(t_arr[np.argmax(below)]) if below.any() else None,
        "design": design_summary(pr),
        **pr.spectra,
        **({} if pr.fleet is None else plant_record(pr)),
    }
    columns = {
        name: Xs[..., j]
        for j, name in enumerate(["u_b", "v_b", "w_b", "p", "q", "r", "roll", "pitch", "yaw", "x", "y", "z"])
    }
    columns["position_error"] = pos_err
    columns["attitude_error"] = att_err
    columns["observer_error"] = obs_err
    marks = [(tk, "switch") for tk in np.arange(sc.switch_period, sc.duration, sc.switch_period)]
    return RunResult(sc, status, message, metrics, Trajectory(t_arr, list(sc.uavs), columns), marks, swarm_plots)


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2 * np.pi) - np.pi


def summary(metrics: dict) -> list[str]:
    """The lines ``platoon run`` prints for a swarm run."""
    return figure_lines(metrics, ("final_max_formation_error_m", "final_max_attitude_error_rad", "max_motor_speed_rpm"))
