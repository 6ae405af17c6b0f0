"""Two Cars, the paper's Figure 1b, as a batched environment.

Two cars drive toward each other on one lane and each steers. They pass only if both swerve to
their own left or both to their own right; swerving to the same side of the road, or too little,
is a collision. The two coordinated modes are equally good, and nothing in the game says which
one to pick: the pair must agree (Sec. 1 of the paper). ``n_agents = 2 * n_pairs``: several
independent pairs, one per lane, ordered pair by pair, make the number of agreements needed a
scaling knob. The rules and the reason for each are in ``docs/games.md``.

Each car works in its own frame: ``progress`` along its direction of travel from its start,
``lateral`` offset from the lane's centre line and ``heading`` from the lane direction, both
positive to its own left. A steering action is in [-1, 1], -1 full left, +1 full right.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from PIL import Image, ImageDraw

from fle.fields import F
from fle.envs.base import StepResult
from fle.envs.parallel_view import parallel_view_of
from fle.envs.spec import EnvError, EnvSpec, register_env
from fle.envs.seeded import SeededGame, draw_uniform, first_episode_stats, spawn_env_rngs


@dataclass
class TwoCarsSettings:
    gap: float = F(2.0, "Distance along the lane between the two cars of a pair at reset.",
                   min=0.0, min_exclusive=True)
    speed: float = F(0.1, "Distance a car drives per step; it drives at this speed along its "
                     "heading and cannot brake.", min=0.0, min_exclusive=True)
    steer_rate: float = F(0.15, "Heading change per step at full steering, radians.",
                          min=0.0, min_exclusive=True)
    max_heading: float = F(0.5, "Largest heading away from the lane direction, radians; below "
                           "pi/2, so a car always moves forward and the pair always meets.",
                           min=0.0, max=1.5, min_exclusive=True)
    road_half_width: float = F(0.3, "Largest lateral offset of a car's centre from the lane's "
                               "centre line (lane plus shoulders); below car_width, so that no "
                               "car can dodge alone.", min=0.0, min_exclusive=True)
    car_width: float = F(0.4, "The cars collide when their centres are less than this apart "
                         "sideways as they meet; below 2 * road_half_width, or no pair could pass.",
                         min=0.0, min_exclusive=True)
    pass_reward: float = F(1.0, "Reward of each car of a pair that passes.")
    collision_reward: float = F(-1.0, "Reward of each car of a pair that collides.")
    steer_cost: float = F(0.01, "Cost per step of steering, times the squared action: small, so "
                          "that swerving pays but driving straight is free.", min=0.0)
    max_steps: int = F(20, "Time limit (a truncation). With the defaults every pair meets by "
                       "step 12, so episodes end by the meeting (a termination).", min=1)
    start_jitter: float = F(0.1, "Each reset draws every car's lateral offset and heading "
                            "uniformly within +-start_jitter times road_half_width and "
                            "max_heading; 0 starts every episode straight on the centre line.",
                            min=0.0, max=1.0)
    one_hot_id: bool = F(True, "Append a one-hot agent id to each observation: a policy shared by "
                         "all agents needs it to tell them apart, per-agent actors do not.")
    render_size: int = F(256, "Width of a rendered frame in pixels.", min=32)


class TwoCars(SeededGame):
    """``n_envs`` roads of ``n_agents / 2`` lanes, one pair of cars per lane. Actions
    ``[n_envs, n_agents, 1]``: steering. Agents ``2p`` and ``2p + 1`` are pair ``p``'s car going
    east and car going west. Observation of a car, in its own frame: ``[progress / gap,
    lateral / road_half_width, heading / max_heading, other's forward distance / gap, other's
    lateral offset / (2 road_half_width)]`` then, with ``one_hot_id``, its one-hot id."""

    act_dim = 1
    obs_low = -1.0
    obs_high = 1.0
    episode_stat_names = ("passed", "mode", "left_left", "right_right")

    def __init__(self, settings: TwoCarsSettings, n_agents: int, n_envs: int = 1,
                 seed: int | Sequence | None = None):
        if n_agents % 2:
            raise EnvError(f"env 'two_cars' needs an even number of agents (2 per lane), got {n_agents}")
        if settings.car_width >= 2.0 * settings.road_half_width:
            raise EnvError(f"env.car_width ({settings.car_width}) must be below 2 * "
                           f"env.road_half_width ({2.0 * settings.road_half_width}), or no pair can pass")
        self.settings = settings
        self.n_agents = n_agents
        self.n_pairs = n_agents // 2
        self.n_envs = n_envs
        self.obs_dim = 5 + (n_agents if settings.one_hot_id else 0)
        self._ids = np.eye(n_agents, dtype=np.float32)
        shape = (n_envs, self.n_pairs, 2)
        self.progress, self.lateral, self.heading = np.zeros(shape), np.zeros(shape), np.zeros(shape)
        self.t = np.zeros(n_envs, np.int64)
        self.met = np.zeros((n_envs, self.n_pairs), bool)
        self.mode = np.zeros((n_envs, self.n_pairs))  # +1 passed left/left, -1 right/right, 0 not
        self.last_mode = self.mode.copy()  # after each step, before the auto-reset: pair_mode_shares reads it
        self._rngs = spawn_env_rngs(seed, n_envs)
        self._start(np.arange(n_envs))

    def set_state(self, progress=0.0, lateral=0.0, heading=0.0, t=0) -> np.ndarray:
        """Put every car in a hand-chosen state (each broadcast to ``[n_envs, n_agents]``, in
        agent order) with no pair met yet; returns the observation."""
        shape = (self.n_envs, self.n_pairs, 2)

        def per_car(value):
            flat = np.broadcast_to(np.asarray(value, float), (self.n_envs, self.n_agents))
            return flat.reshape(shape).copy()

        self.progress, self.lateral, self.heading = per_car(progress), per_car(lateral), per_car(heading)
        self.t = np.broadcast_to(np.asarray(t, np.int64), (self.n_envs,)).copy()
        self.met[:] = False
        self.mode[:] = 0.0
        return self._obs()

    def _start(self, which: np.ndarray) -> None:
        """Begin a new episode in copies ``which``: cars at their starts, near the centre line."""
        s = self.settings
        shape = (len(which), self.n_pairs, 2)
        u = 2.0 * draw_uniform(self._rngs, which, 2 * self.n_agents) - 1.0
        self.progress[which] = 0.0
        self.lateral[which] = s.start_jitter * s.road_half_width * u[:, :self.n_agents].reshape(shape)
        self.heading[which] = s.start_jitter * s.max_heading * u[:, self.n_agents:].reshape(shape)
        self.t[which] = 0
        self.met[which] = False
        self.mode[which] = 0.0

    def _obs(self) -> np.ndarray:
        s = self.settings
        ahead = s.gap - self.progress.sum(axis=-1, keepdims=True)  # same for both cars of a pair
        # The other car's offset to my left, in my frame: my left is its right, so it is
        # -(my lateral + its lateral) for both cars of the pair.
        beside = -self.lateral.sum(axis=-1, keepdims=True)
        parts = [
            self.progress / s.gap,
            self.lateral / s.road_half_width,
            self.heading / s.max_heading,
            np.broadcast_to(ahead / s.gap, self.progress.shape),
            np.broadcast_to(beside / (2.0 * s.road_half_width), self.progress.shape),
        ]
        obs = np.stack(parts, axis=-1).reshape(self.n_envs, self.n_agents, 5).astype(np.float32)
        if self.settings.one_hot_id:
            ids = np.broadcast_to(self._ids, (self.n_envs, self.n_agents, self.n_agents))
            obs = np.concatenate([obs, ids], axis=-1)
        return obs

    def step(self, actions: np.ndarray) -> StepResult:
        s = self.settings
        steer = np.clip(np.asarray(actions, float)[..., 0], -1.0, 1.0).reshape(self.n_envs, self.n_pairs, 2)
        driving = ~self.met[..., None]  # a pair that has met is done: its cars stop counting

        # Steering right (+1) turns the heading clockwise, i.e. away from the car's left.
        heading = np.clip(self.heading - s.steer_rate * steer, -s.max_heading, s.max_heading)
        heading = np.where(driving, heading, self.heading)
        progress = np.where(driving, self.progress + s.speed * np.cos(heading), self.progress)
        lateral = np.clip(self.lateral + s.speed * np.sin(heading), -s.road_half_width, s.road_half_width)
        lateral = np.where(driving, lateral, self.lateral)

        # The pair meets in the step where the distance between the cars along the lane drops to
        # 0; their sideways distance then is read at that instant, interpolated within the step,
        # so the outcome does not depend on how far the cars jump per step.
        ahead_before = s.gap - self.progress.sum(axis=-1)
        ahead_after = s.gap - progress.sum(axis=-1)
        meets = ~self.met & (ahead_after <= 0.0)
        closed = ahead_before - ahead_after
        frac = np.clip(np.divide(ahead_before, closed, out=np.ones_like(closed), where=closed > 0), 0.0, 1.0)
        left_sum_before = self.lateral.sum(axis=-1)  # both own-left offsets: their sideways gap
        left_sum = left_sum_before + frac * (lateral.sum(axis=-1) - left_sum_before)
        passes = meets & (np.abs(left_sum) >= s.car_width)
        # Both swerved to their own left (sum > 0) or both to their own right (sum < 0).
        self.mode = np.where(passes, np.sign(left_sum), self.mode)
        self.met |= meets

        self.progress, self.lateral, self.heading = progress, lateral, heading
        self.t += 1

        outcome = np.where(meets, np.where(passes, s.pass_reward, s.collision_reward), 0.0)
        reward = outcome[..., None] - s.steer_cost * steer ** 2 * driving
        reward = reward.reshape(self.n_envs, self.n_agents).astype(np.float32)
        terminated = self.met.all(axis=-1)  # every pair has met: the game is decided
        truncated = (self.t >= s.max_steps) & ~terminated
        stats = {
            "passed": np.mean(self.mode != 0.0, axis=-1),
            "mode": np.mean(self.mode, axis=-1),
            "left_left": np.mean(self.mode > 0.0, axis=-1),
            "right_right": np.mean(self.mode < 0.0, axis=-1),
        }
        self.last_mode[...] = self.mode
        obs, final_obs = self._autoreset(terminated | truncated)
        return StepResult(obs=obs, reward=reward, terminated=terminated, truncated=truncated,
                          final_obs=final_obs, episode_stats=stats)

    def render(self, index: int = 0) -> np.ndarray:
        """One lane per pair, west to east; the east-bound car blue, the west-bound red. A lane
        turns green when its pair has passed, red when it has collided."""
        s = self.settings
        car_length = _CAR_ASPECT * s.car_width
        scale = s.render_size / (s.gap + 2.0 * car_length)  # pixels per unit of length
        paved = s.road_half_width + s.car_width / 2.0
        lane_px = (2.0 * paved + _LANE_SPACING * s.car_width) * scale
        height = 2 * int(np.ceil(self.n_pairs * lane_px / 2.0))  # even, as video encoders want
        image = Image.new("RGB", (s.render_size, height), _BACKGROUND)
        draw = ImageDraw.Draw(image)
        for p in range(self.n_pairs):
            centre_y = (p + 0.5) * lane_px
            road = _ROAD
            if self.met[index, p]:
                road = _PASSED if self.mode[index, p] != 0.0 else _COLLIDED
            draw.rectangle([0, centre_y - paved * scale, s.render_size, centre_y + paved * scale], fill=road)
            draw.line([(0, centre_y), (s.render_size, centre_y)], fill=_MARKING, width=1)
            # World frame: x east from the road's middle, y north. The east-bound car's own frame
            # is the world's; the west-bound car's is turned half a circle.
            for car, sign in ((0, 1.0), (1, -1.0)):
                x = sign * (self.progress[index, p, car] - s.gap / 2.0)
                y = sign * self.lateral[index, p, car]
                angle = self.heading[index, p, car] + (0.0 if car == 0 else np.pi)
                forward = np.array([np.cos(angle), np.sin(angle)])
                left = np.array([-forward[1], forward[0]])
                corners = [np.array([x, y]) + a * car_length / 2.0 * forward + b * s.car_width / 2.0 * left
                           for a, b in ((1, 1), (1, -1), (-1, -1), (-1, 1))]
                draw.polygon([((cx + s.gap / 2.0 + car_length) * scale, centre_y - cy * scale)
                              for cx, cy in corners], fill=_CAR_COLOURS[car], outline=_MARKING)
        return np.asarray(image, dtype=np.uint8)


# Drawing only: a car's length in car widths, the space between lanes in car widths, RGB colours.
_CAR_ASPECT, _LANE_SPACING = 1.5, 0.5
_BACKGROUND, _ROAD, _MARKING = (235, 235, 225), (120, 120, 125), (250, 250, 250)
_PASSED, _COLLIDED = (90, 160, 90), (190, 80, 80)
_CAR_COLOURS = ((31, 119, 180), (214, 39, 40))


def mode_shares(policy_act: Callable[[np.ndarray], np.ndarray], settings: TwoCarsSettings,
                n_agents: int, n_samples: int, seed: int | None = 0) -> dict[str, float]:
    """Share of pair-episodes, over ``n_samples`` episodes from one fixed start (every car
    straight on its lane's centre line), that pass left/left, pass right/right, or collide (or,
    with a short time limit, never meet).

    ``policy_act(obs [n_samples, n_agents, obs_dim]) -> actions`` acts for all copies at once;
    any spread across modes comes from the policy's own randomness (FLE's sampled latent).
    """
    env = TwoCars(settings, n_agents, n_samples, seed)
    stats = first_episode_stats(env, policy_act, env.set_state())
    return {"left_left": float(np.mean(stats["left_left"])),
            "right_right": float(np.mean(stats["right_right"])),
            "collided": float(np.mean(1.0 - stats["passed"]))}


def pair_mode_shares(policy_act: Callable[[np.ndarray], np.ndarray], settings: TwoCarsSettings,
                     n_agents: int, n_samples: int, seed: int | None = 0) -> list[dict[str, float]]:
    """``mode_shares`` for each pair apart (one dict per pair, in pair order): with several pairs
    the pooled shares mix the pairs, so a team whose pairs pass different ways looks split even
    when each pair always gives the same answer."""
    env = TwoCars(settings, n_agents, n_samples, seed)
    mode = first_episode_stats(env, policy_act, env.set_state(), read=lambda res: {"mode": env.last_mode})["mode"]
    return [{"left_left": float(np.mean(m > 0.0)), "right_right": float(np.mean(m < 0.0)),
             "collided": float(np.mean(m == 0.0))} for m in mode.T]


register_env(EnvSpec(
    name="two_cars",
    description="Figure 1b: pairs of cars drive head-on; each pair passes only if both swerve to "
                "their own left or both to their own right. n_agents = 2 per pair.",
    settings=TwoCarsSettings,
    make_vec=TwoCars,
    make_parallel=parallel_view_of(TwoCars),
    min_agents=2,
    agents_multiple_of=2,
    # The defaults are the canonical game; more pairs change only how many must agree.
    presets={"paper": lambda n_agents: {}},
    vectorised=True,
    mode_shares=mode_shares,
    mode_names=("left_left", "right_right", "collided"),
))
