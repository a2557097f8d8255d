"""Oracle controllers: the same start/goal task as the pixel controller, driven from the true state.

They are the ceiling that control from pixels is measured against (``eval.control`` runs one
beside every model run, on the same start/goal pairs):

* point mass, fetch (no kinematic chain): PID on the true-state error in widths of the state
  box, e_t = (s_goal − s_t) / (high − low) (:class:`StatePID`);
* arms (reachers, Pandas): task-space resolved motion rate control (Liégeois 1977),
  θ̇ = J⁺ ẋ − α (I − J⁺J) ∂g/∂θ with the pytorch-kinematics Jacobian
  (:class:`ResolvedMotionRateOracle`, :func:`controllers.laws.resolved_motion_rate`).

Every policy is a :class:`controllers.episode.Policy` (``reset(goal, x_goal)`` and
``policy(state_t, x_t) -> u_t``), like the latent controller, so
:func:`controllers.episode.run_episode` runs both.
"""

import math

import numpy as np
import torch
from tensordict import TensorDict
from torch import Tensor

from controllers.episode import Policy
from controllers.laws import PIDController, resolved_motion_rate
from data_gen import kinematics
from data_gen.mujoco_env import MujocoEnv
from nvae.errors import UserError

RMRC_NULL_RATE = 0.5  # α Δt: share of the null-space joint error removed per step


def make_oracle(env: MujocoEnv, space: str, terms: str, kp: float, ki: float, kd: float,
                u_max: float = 1.0) -> tuple[Policy, str]:
    """The oracle policy for ``env`` and its name.

    Arguments:
        space: ``"auto"`` (task space for arms, else state space), ``"task"`` or ``"joint"``
            (PID on the true state error, arms included).
        terms: PID terms of a state-space oracle (``"p"``, ``"pi"``, ``"pd"``, ``"pid"``); the
            gains of absent terms are ignored.
        kp, ki, kd: gains, action per state-box width (and per s, per 1/s).
        u_max: actions are clipped to [−u_max, u_max].

    Returns:
        ``(policy, "resolved_motion_rate" | "state_<terms>")``.
    """
    if terms not in ("p", "pi", "pd", "pid"):
        raise UserError(f"unknown oracle PID terms {terms!r}; valid: p, pi, pd, pid")
    arm = bool(getattr(env, "end_effectors", ()))
    if space == "task" or (space == "auto" and arm):
        if not arm:
            raise UserError(f"{type(env).__name__} has no kinematic chain; use the joint-space oracle")
        return ResolvedMotionRateOracle(env, u_max), "resolved_motion_rate"
    gains = {"kp": kp, "ki": ki if "i" in terms else 0.0, "kd": kd if "d" in terms else 0.0}
    return StatePID(env, PIDController(**gains, dt=env.dt, u_max=u_max)), f"state_{terms}"


class StatePID:
    """Oracle for state spaces without a chain: PID on e_t = (s_goal − s_t) / (high − low)."""

    def __init__(self, env: MujocoEnv, pid: PIDController):
        self.pid = pid
        self.width = torch.as_tensor(env.state_high - env.state_low, dtype=torch.float32)
        self.goal: Tensor | None = None

    def reset(self, goal: np.ndarray, x_goal: Tensor) -> None:
        self.goal = torch.as_tensor(goal, dtype=torch.float32)
        self.pid.reset()

    def __call__(self, state: Tensor, x_t: Tensor) -> Tensor:
        return self.pid((self.goal - state) / self.width)


class ResolvedMotionRateOracle:
    """Oracle for arms: task-space resolved motion rate control along a reference path.

    The end effector follows x_ref,k = FK(θ_ref,k), the forward kinematics of the straight line
    θ_ref,k = θ_0 + min(1, k / K) (θ_goal − θ_0) in joint space, which stays inside the joint box
    (a pure task-space straight line can cross the unreachable region round the base and pin the
    arm at its joint limits); K is the number of steps the largest joint move needs at 80% of
    its speed. Each step, ẋ = (x_ref,k+1 − x_k) / Δt (feed-forward plus feedback),
    θ̇ = J⁺ ẋ − α (I − J⁺J) ∂g/∂θ with g = ½ ‖θ − θ_ref,k+1‖² and α = 0.5 / Δt (the redundant
    joints close half their distance to the reference per step, so a redundant arm ends at the
    goal's joint angles, not only at its end-effector position), and the action is θ̇ over the
    joints' measured speed per unit action, clipped (see the module doc).
    """

    SPEED_MARGIN = 0.8

    def __init__(self, env: MujocoEnv, u_max: float = 1.0, alpha: float | None = None):
        self.env, self.kin, self.u_max = env, kinematics, u_max
        self.alpha = RMRC_NULL_RATE / env.dt if alpha is None else alpha
        self.speed = joint_speed_per_action(env)
        self.goal: Tensor | None = None
        self.start: Tensor | None = None
        self.k = 0

    def reset(self, goal: np.ndarray, x_goal: Tensor) -> None:
        self.goal, self.start, self.k = torch.as_tensor(goal, dtype=torch.float64), None, 0

    def _reference(self, k: int) -> tuple[Tensor, Tensor]:
        """(θ_ref,k, x_ref,k): the joint-space line at step k and its end-effector positions."""
        step = self.u_max * self.SPEED_MARGIN * self.speed.abs() * self.env.dt
        steps = max(1, math.ceil(float(((self.goal - self.start).abs() / step).max())))
        theta = self.start + min(1.0, k / steps) * (self.goal - self.start)
        return theta, self.kin.forward_kinematics(self.env, theta[None])[0]

    def __call__(self, state: Tensor, x_t: Tensor) -> Tensor:
        q = state.to(torch.float64)[None]
        if self.start is None:
            self.start = q[0].clone()
        ee, jac = self.kin.forward_kinematics(self.env, q)[0], self.kin.jacobian(self.env, q)[0]
        self.k += 1
        theta_ref, ee_ref = self._reference(self.k)
        task_velocity = (ee_ref - ee) / self.env.dt
        cost_gradient = q[0] - theta_ref  # ∂/∂θ of ½ ‖θ − θ_ref‖²
        qdot = resolved_motion_rate(jac, task_velocity, cost_gradient, self.alpha)
        return (qdot / self.speed).clamp(-self.u_max, self.u_max).float()


def joint_speed_per_action(env: MujocoEnv, probe: float = 0.5) -> Tensor:
    """Joint speed per unit of action (rad/s), measured: one step of u = probe on every joint from
    the middle of the state box, minus the drift of one step of u = 0, over probe · Δt."""
    middle = torch.as_tensor((env.state_low + env.state_high) / 2, dtype=torch.float32)
    moved = []
    for u in (probe, 0.0):
        td = env.reset(TensorDict({"init_state": middle}, batch_size=[]))
        td["action"] = torch.full((len(env.action_names),), u)
        moved.append(env.step(td)["next"]["state"].double() - middle.double())
    speed = (moved[0] - moved[1]) / (probe * env.dt)
    return torch.where(speed.abs() > 1e-6, speed, torch.ones_like(speed))
