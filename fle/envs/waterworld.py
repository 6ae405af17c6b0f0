"""Waterworld as the paper ran it (``shared/specs/waterworld.md``), batched.

``n_envs`` copies of the game are one set of arrays and every rule is one array operation over
all copies, agents and objects at once. The disc state is stored component-major,
``[4, n_discs, n_envs]`` with rows ``x, y, vx, vy`` and the discs ordered food, poison,
pursuers (the order of the observation's blocks). The sensing arrays are
``[n_sensors, n_discs, n_agents, n_envs]``: with the environment axis innermost every large
operation runs over long contiguous rows, and per-pair values broadcast over the outermost ray
axis for free. Only observations, actions and rewards take the project's
``[n_envs, n_agents, dim]`` shape.

Random numbers come from a counter-based stream: every number env ``b`` draws is a hash of
(its key, its event count, the disc and component it is for), so an env's episodes are the same
alone or in a batch of any size, and respawning or resetting any subset of envs is one array
operation. The keys come from one child :class:`numpy.random.SeedSequence` per env, spawned
from the seed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from fle.fields import F
from fle.envs.base import StepResult, VecEnv
from fle.envs.parallel_view import parallel_view_of
from fle.envs.spec import EnvError, EnvSpec, register_env


@dataclass
class WaterworldSettings:
    """The ``env.<key>`` settings; defaults are the paper's table (spec, "The paper's settings")."""

    n_evaders: int = F(5, "Number of food targets (paper: 5).", min=0)
    n_poison: int = F(5, "Number of poison targets (paper: 5).", min=0)
    n_coop: int | None = F(None, "Pursuers that must touch a food at once to catch it; null means all "
                           "agents (paper: each food must be collected by all agents).", min=1)
    capture_rule: str = F("exact", "'exact': a food is caught when exactly n_coop pursuers touch it (the "
                          "paper's variant); 'at_least': n_coop or more (the original MADRL).",
                          choices=("exact", "at_least"))
    n_sensors: int = F(10, "Sensor rays per pursuer, at angles 2*pi*k/n_sensors (paper: 10).", min=1)
    radius: float = F(0.06, "Radius of every disc: pursuers, food and poison (paper: 0.06).",
                      min=0.0, max=0.5, min_exclusive=True)
    sensor_range: float = F(0.6, "Length of a sensor ray (paper: 0.6).", min=0.0, min_exclusive=True)
    food_reward: float = F(10.0, "Reward of every pursuer touching a caught food (paper: 10).")
    poison_reward: float = F(-1.0, "Reward of the one pursuer touching a poison (paper: -1).")
    encounter_reward: float = F(0.01, "Shaping reward for touching a food that only this pursuer "
                                "touches (paper: 0.01).")
    control_penalty: float = F(-0.5, "Reward per unit of |action_scale * a|^2 (paper: -0.5).")
    action_scale: float = F(0.01, "Velocity change per unit action, v += action_scale * a "
                            "(paper: 0.01).", min=0.0, min_exclusive=True)
    ev_speed: float = F(0.01, "Food velocity is (U[0,1)^2 - 0.5) * ev_speed (paper: 0.01).", min=0.0)
    poison_speed: float = F(0.01, "Poison velocity is (U[0,1)^2 - 0.5) * poison_speed (paper: 0.01).",
                            min=0.0)
    max_steps: int = F(1000, "Steps per episode; the cut is a truncation (paper: 1000).", min=1)
    speed_features: bool = F(True, "Observe the closing speed along each ray next to each distance "
                             "(6K+2+N features; false: 3K+2+N).")
    obstacle: bool = F(False, "Add the original MADRL world's circular obstacle at (0.5, 0.5) "
                       "(not in the paper's variant).")
    obstacle_radius: float = F(0.2, "Radius of the obstacle (MADRL: 0.2).", min=0.0, max=0.5,
                               min_exclusive=True)
    reward: str = F("local", "'local': each pursuer its own reward (the paper); 'global': every "
                    "pursuer gets the team sum.", choices=("local", "global"))
    scene: str = F("random", "'random': uniform random layout at reset; 'didactic': the fixed scene "
                   "of the paper's Figure 7a (2 pursuers, 2 food at rest, no poison).",
                   choices=("random", "didactic"))
    render_size: int = F(400, "Side of a rendered frame in pixels.", min=16)
    render_sensors: bool = F(True, "Draw each pursuer's sensor rays, up to what they sense, in frames.")


PAPER = {
    "n_evaders": 5, "n_poison": 5, "capture_rule": "exact", "n_sensors": 10, "radius": 0.06,
    "sensor_range": 0.6, "food_reward": 10.0, "poison_reward": -1.0, "encounter_reward": 0.01,
    "control_penalty": -0.5, "action_scale": 0.01, "ev_speed": 0.01, "poison_speed": 0.01,
    "max_steps": 1000, "reward": "local", "obstacle": False, "scene": "random",
}
"""The paper's table (spec); ``n_coop`` = the number of agents is added by the preset."""

OBSTACLE_CENTRE = (0.5, 0.5)
"""Where the original MADRL world had its obstacle (spec, "World")."""

DIDACTIC_PURSUERS = ((0.43, 0.3), (0.57, 0.3))
DIDACTIC_FOOD = ((0.1764, 0.5351), (0.8236, 0.5351))
"""The didactic scene (paper, Figure 7a): the pursuers side by side, one food up-left and one
up-right, mirror images about the pursuers' midline so that both are equally attractive to the
team. The food lie 0.4 from the pursuers' midpoint along the 144 and 36 degree rays, so with the
paper's 10 sensors and radius each pursuer senses both targets and its partner."""

# Counter-based random stream: the splitmix64 output function (Steele, Lea & Flood, 2014)
# applied to key + counter * golden gamma. Distinct counters of one key never collide.
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
_NOT_SENSED = np.float32(1e30)  # added to a projection whose object the ray misses


def _hash_uniform(key: np.ndarray, counter: np.ndarray) -> np.ndarray:
    """U[0, 1) float32, a pure function of (key, counter), elementwise (uint64 arrays wrap)."""
    z = key + counter * _GOLDEN
    z ^= z >> np.uint64(30)
    z *= _MIX1
    z ^= z >> np.uint64(27)
    z *= _MIX2
    z ^= z >> np.uint64(31)
    return (z >> np.uint64(40)).astype(np.float32) * np.float32(2.0 ** -24)


class WaterworldVec(VecEnv):
    """``n_envs`` Waterworld games stepped together (spec, "One step, in this order").

    ``WaterworldVec(settings, n_agents, n_envs=1, seed=None)``; ``seed`` as in :meth:`reset`.
    :meth:`set_state` lays out a scene by hand.
    """

    # captures and poison hits are counts; the rest say how near the team came to a joint capture
    # (issue 28: why a team stops catching together): `spread`, the pursuers' mean distance from
    # their centroid, `food_crowd`, the most pursuers touching any one food (a capture needs
    # n_coop), both averaged over the episode's steps; `solo_touches`, the (food, step) pairs
    # with one pursuer alone on the food, the encounter reward's events
    episode_stat_names = ("captures", "poison_hits", "spread", "food_crowd", "solo_touches")

    def __init__(self, settings: WaterworldSettings, n_agents: int, n_envs: int = 1,
                 seed: int | Sequence[int] | None = None):
        s = settings
        n_coop = n_agents if s.n_coop is None else s.n_coop
        if n_coop > n_agents:
            raise EnvError(f"env.n_coop = {n_coop} exceeds the {n_agents} agents: no food could be caught")
        if s.scene == "didactic" and n_agents != 2:
            raise EnvError(f"env 'waterworld' scene 'didactic' (the paper's Figure 7a) needs 2 agents, "
                           f"got {n_agents}")
        if s.scene == "didactic" and (s.n_evaders, s.n_poison) != (2, 0):
            raise EnvError("env scene 'didactic' needs env.n_evaders=2 and env.n_poison=0 "
                           f"(got {s.n_evaders} and {s.n_poison}); use the 'didactic' preset")
        if n_envs < 1:
            raise EnvError(f"n_envs must be >= 1, got {n_envs}")
        self.settings = s
        self.n_envs, self.n_agents, self.act_dim = n_envs, n_agents, 2
        self.n_coop = n_coop
        self.n_food, self.n_poison = s.n_evaders, s.n_poison
        self.n_discs = self.n_food + self.n_poison + n_agents
        k = s.n_sensors
        per_type = 2 * k if s.speed_features else k
        self.obs_dim = 3 * per_type + 2 + n_agents

        # disc slices in the order of the observation's blocks: food, poison, pursuers (allies)
        self._food = slice(0, self.n_food)
        self._poison = slice(self.n_food, self.n_food + self.n_poison)
        self._objects = slice(0, self.n_food + self.n_poison)
        self._pursuers = slice(self.n_food + self.n_poison, self.n_discs)
        self._types = (self._food, self._poison, self._pursuers)

        # world state, [x y vx vy, disc, env]; see the module docstring
        self.state = np.zeros((4, self.n_discs, n_envs), np.float32)
        self.t = np.zeros(n_envs, np.int64)
        self.captures = np.zeros(n_envs, np.int64)
        self.poison_hits = np.zeros(n_envs, np.int64)
        self.spread_sum = np.zeros(n_envs, np.float64)  # sums over the episode's steps
        self.crowd_sum = np.zeros(n_envs, np.float64)
        self.solo_touches = np.zeros(n_envs, np.int64)
        self._speed = np.zeros((self.n_discs, 1), np.float32)  # launch speed of each disc
        self._speed[self._food] = s.ev_speed
        self._speed[self._poison] = s.poison_speed
        self._key = self._keys(seed)
        self._draws = np.zeros(n_envs, np.uint64)  # events drawn so far by each env's stream

        angles = 2.0 * np.pi * np.arange(k) / k  # spec: rays fixed in the world frame
        self.rays = np.stack([np.cos(angles), np.sin(angles)], 1).astype(np.float32)  # [K, 2]
        # +inf on the (pursuer i, disc i) pairs: a pursuer never senses itself
        self._self_pair = np.zeros((self.n_discs, n_agents, 1), np.float32)
        self._self_pair[self._pursuers.start + np.arange(n_agents), np.arange(n_agents)] = np.inf

        # preallocated sensing buffers, [K, disc, agent, env], and the features, [feature, agent,
        # env], whose one-hot agent id rows never change; in a namespace, not attributes, so
        # that VecEnv.state_dict leaves this scratch space out of checkpoints
        big = (k, self.n_discs, n_agents, n_envs)
        self._scratch = SimpleNamespace(d=np.empty(big, np.float32), tmp=np.empty(big, np.float32),
                                        missed=np.empty(big, bool),
                                        features=np.zeros((self.obs_dim, n_agents, n_envs), np.float32))
        self._scratch.features[self.obs_dim - n_agents + np.arange(n_agents), np.arange(n_agents)] = 1.0
        self.reset()

    # -- seeding and random draws ---------------------------------------------------------------

    def reset(self, seed: int | Sequence[int] | None = None) -> np.ndarray:
        """Start a new episode in every copy.

        ``seed``: an int spawns one child seed per env (env 0 of any batch is then the game a
        single env gets from the same int); a sequence gives env ``b`` the seed ``seed[b]``
        (the same game as a single env seeded with ``[seed[b]]``); None goes on with the current
        streams (seeded from the OS at construction when no seed was given).
        """
        if seed is not None:
            self._key = self._keys(seed)
            self._draws[:] = 0
        self._reset_envs(np.ones(self.n_envs, bool))
        return self._observe(self._contacts())

    def _keys(self, seed) -> np.ndarray:
        if seed is not None and np.ndim(seed) == 1:
            if len(seed) != self.n_envs:
                raise EnvError(f"got {len(seed)} seeds for {self.n_envs} envs")
            children = [np.random.SeedSequence(int(x)) for x in seed]
        else:
            children = np.random.SeedSequence(seed).spawn(self.n_envs)
        return np.array([c.generate_state(1, np.uint64)[0] for c in children], np.uint64)

    def _uniform(self, env: np.ndarray, disc: np.ndarray) -> np.ndarray:
        """``[4, *shape]`` U[0, 1) numbers for (env, disc) index arrays of one broadcast shape:
        those of that disc in env ``env``'s current event. Every step and every reset is an event
        (``_draws`` counts them), so no two draws of an env share a counter."""
        env, disc = np.broadcast_arrays(env, disc)
        counter = (self._draws[env] * np.uint64(self.n_discs) + disc.astype(np.uint64)) * np.uint64(4)
        component = np.arange(4, dtype=np.uint64).reshape((4,) + (1,) * env.ndim)
        return _hash_uniform(self._key[env], counter + component)

    # -- the step (spec, "One step, in this order") ----------------------------------------------

    def step(self, actions: np.ndarray) -> StepResult:
        s = self.settings
        if np.shape(actions) != (self.n_envs, self.n_agents, self.act_dim):
            raise ValueError(f"actions must be [n_envs, n_agents, 2] = {(self.n_envs, self.n_agents, 2)}, "
                             f"got {np.shape(actions)}")
        x, v = self.state[0:2], self.state[2:4]
        p = self._pursuers
        # 1. v_i += action_scale * a_i; x_i += v_i (no speed cap); clip to the square and zero the
        #    velocity components that crossed a wall
        dv = np.clip(actions, -1.0, 1.0).astype(np.float32).transpose(2, 1, 0) * np.float32(s.action_scale)
        v[:, p] += dv
        x[:, p] += v[:, p]
        outside = (x[:, p] < 0.0) | (x[:, p] > 1.0)
        np.clip(x[:, p], 0.0, 1.0, out=x[:, p])
        v[:, p][outside] = 0.0
        if s.obstacle:
            self._keep_out_of_obstacle(p, bounce=False)
        # 2. control penalty on |action_scale * a_i|^2
        reward = np.float32(s.control_penalty) * np.einsum("cib,cib->ib", dv, dv)
        # 3. contacts: |x_i - x_j| <= 2 radius, objects at their positions before they move (8)
        touch = self._contacts()
        n_touching = touch.sum(axis=1)  # [object, env]
        # 4.-6. food caught by n_coop pursuers, poison hit by exactly one, encounters: the value
        #    of touching each object this step, summed over what each pursuer touches
        food_n = n_touching[self._food]
        caught = food_n >= self.n_coop if s.capture_rule == "at_least" else food_n == self.n_coop
        hit = n_touching[self._poison] == 1
        solo = food_n == 1
        value = np.empty(n_touching.shape, np.float32)
        value[self._food] = s.food_reward * caught + s.encounter_reward * solo
        value[self._poison] = s.poison_reward * hit
        reward += np.einsum("jib,jb->ib", touch, value, dtype=np.float32)
        if s.reward == "global":
            reward[:] = reward.sum(axis=0)
        self.captures += caught.sum(axis=0)
        self.poison_hits += hit.sum(axis=0)
        self.solo_touches += solo.sum(axis=0)
        if len(food_n):
            self.crowd_sum += food_n.max(axis=0)
        # the pursuers' positions this step, as touched (a view: p is a slice); written out rather
        # than as mean() and einsum(), which cost three times as much on 8 copies and give the same bits
        xp = x[:, p]
        rel = xp - xp.sum(axis=1, keepdims=True) / np.float32(self.n_agents)
        self.spread_sum += np.sqrt(rel[0] * rel[0] + rel[1] * rel[1]).sum(axis=0) / np.float32(self.n_agents)
        # 7. caught food and hit poison respawn at a uniform position with a fresh velocity
        respawn = np.concatenate([caught, hit])
        if respawn.any():
            disc, env = np.nonzero(respawn)
            self._place(env, disc)
        # 8. food and poison move and bounce off the walls, positions not clipped: the component
        #    normal to a crossed wall flips, written as "points back inside" so that a disc still
        #    outside after its flip (set by hand, say) is not flipped outward again
        o = self._objects
        x[:, o] += v[:, o]
        speed = np.abs(v[:, o])
        v[:, o] = np.where(x[:, o] < 0.0, speed, np.where(x[:, o] > 1.0, -speed, v[:, o]))
        if s.obstacle:
            self._keep_out_of_obstacle(o, bounce=True)
        # 9. observations; the time limit is a truncation, the game never terminates
        self.t += 1
        self._draws += np.uint64(1)
        obs = self._observe(touch)
        truncated = self.t >= s.max_steps
        stats = {"captures": self.captures.astype(np.float64),
                 "poison_hits": self.poison_hits.astype(np.float64),
                 "spread": self.spread_sum / self.t, "food_crowd": self.crowd_sum / self.t,
                 "solo_touches": self.solo_touches.astype(np.float64)}
        final_obs = obs
        if truncated.any():
            final_obs = obs.copy()
            self._reset_envs(truncated)
            obs[truncated] = self._observe(self._contacts())[truncated]
        return StepResult(obs=obs, reward=reward.T.copy(), terminated=np.zeros(self.n_envs, bool),
                          truncated=truncated, final_obs=final_obs, episode_stats=stats)

    def _contacts(self) -> np.ndarray:
        """``[object, agent, env]`` bool: pursuer i touches object j (spec, step 3)."""
        x = self.state[0:2]
        rel = x[:, self._objects, None, :] - x[:, None, self._pursuers, :]
        dist2 = np.einsum("cjib,cjib->jib", rel, rel)
        return dist2 <= np.float32((2.0 * self.settings.radius) ** 2)

    def _place(self, env: np.ndarray, disc: np.ndarray) -> None:
        """A uniform position in the square and a fresh velocity (U[0,1)^2 - 0.5) * speed for
        each (env, disc); pursuers start at rest (spec, "World")."""
        u = self._uniform(env, disc)
        self.state[0:2, disc, env] = u[0:2]
        self.state[2:4, disc, env] = (u[2:4] - np.float32(0.5)) * self._speed[disc, 0]
        if self.settings.obstacle:
            self._push_out_of_obstacle(env, disc)

    def _reset_envs(self, done: np.ndarray) -> None:
        env = np.flatnonzero(done)
        if self.settings.scene == "didactic":
            # fixed by the scene, not the seed: targets at rest (spec, "The didactic scene")
            layout = np.array(DIDACTIC_FOOD + DIDACTIC_PURSUERS, np.float32).T  # [2, disc]
            self.state[0:2][:, :, env] = layout[:, :, None]
            self.state[2:4][:, :, env] = 0.0
        else:
            self._place(env[None, :], np.arange(self.n_discs)[:, None])
        self._draws[env] += np.uint64(1)  # the reset is an event of its own
        self._clear_tallies(env)

    def _clear_tallies(self, env) -> None:
        """A new episode's clock and statistics in the envs ``env`` (an index array or a slice)."""
        for tally in (self.t, self.captures, self.poison_hits, self.spread_sum, self.crowd_sum, self.solo_touches):
            tally[env] = 0

    # -- the optional obstacle (spec, "World": kept from the original MADRL world) ---------------

    def _obstacle_geometry(self, x: np.ndarray):
        """Outward unit normal, distance to the centre and the contact distance of each disc."""
        rel = x - np.array(OBSTACLE_CENTRE, np.float32).reshape((2,) + (1,) * (x.ndim - 1))
        dist = np.sqrt(np.einsum("c...,c...->...", rel, rel))
        normal = np.where(dist > 0.0, rel / np.maximum(dist, np.float32(1e-12)),
                          np.array([1.0, 0.0], np.float32).reshape((2,) + (1,) * (x.ndim - 1)))
        return normal, dist, np.float32(self.settings.obstacle_radius + self.settings.radius)

    def _keep_out_of_obstacle(self, discs: slice, bounce: bool) -> None:
        """Pursuers are put back on the obstacle's rim with the inward velocity removed, as at the
        walls; food and poison reflect their inward velocity and are not moved, as at the walls."""
        x, v = self.state[0:2, discs], self.state[2:4, discs]
        normal, dist, contact = self._obstacle_geometry(x)
        inside = dist < contact
        inward = np.minimum(np.einsum("cjb,cjb->jb", v, normal), 0.0) * inside
        v -= (2.0 if bounce else 1.0) * inward * normal
        if not bounce:
            x += np.maximum(contact - dist, 0.0) * normal

    def _push_out_of_obstacle(self, env: np.ndarray, disc: np.ndarray) -> None:
        """A disc placed inside the obstacle is moved radially onto its rim."""
        x = self.state[0:2, disc, env]
        normal, dist, contact = self._obstacle_geometry(x)
        self.state[0:2, disc, env] = x + np.maximum(contact - dist, 0.0) * normal

    # -- sensors and observation (spec, "Sensors and observation of pursuer i") ------------------

    def _observe(self, touch: np.ndarray) -> np.ndarray:
        """``[n_envs, n_agents, obs_dim]``: per ray and object type the distance reading and the
        closing speed, then the touching-food and touching-poison flags, then the one-hot id."""
        s = self.settings
        k = s.n_sensors
        x, v = self.state[0:2], self.state[2:4]
        p = self._pursuers
        rel = x[:, :, None, :] - x[:, None, p, :]  # x_j - x_i, [2, disc, agent, env]
        dist2 = np.einsum("cjib,cjib->jib", rel, rel)
        # ray k senses j when d = ray_k . (x_j - x_i) is in [0, sensor_range] and
        # |x_j - x_i|^2 - d^2 <= radius^2, i.e. d >= lo = sqrt(max(|x_j - x_i|^2 - radius^2, 0))
        lo = np.sqrt(np.maximum(dist2 - np.float32(s.radius ** 2), 0.0)) + self._self_pair
        sc = self._scratch
        d, tmp, missed, features = sc.d, sc.tmp, sc.missed, sc.features
        self._project(rel, d)
        np.less(d, lo, out=missed)
        # a missed object's projection is pushed past any reading; then the smallest d of a type
        # is its reading unless it exceeds sensor_range, in which case the ray senses nothing
        np.multiply(missed, _NOT_SENSED, out=tmp)
        d += tmp
        block = 2 * k if s.speed_features else k
        if s.speed_features:
            v_rel = v[:, :, None, :] - v[:, None, p, :]
            closing = self._project(v_rel, tmp)  # ray_k . (v_j - v_i)
        for t, discs in enumerate(self._types):
            reading = features[t * block: t * block + k]
            speed = features[t * block + k: (t + 1) * block]  # empty without speed features
            if discs.stop == discs.start:  # no object of this type (e.g. no poison)
                reading[:] = 0.0
                speed[:] = 0.0
                continue
            np.minimum.reduce(d[:, discs], axis=1, out=reading)
            sensed = reading <= np.float32(s.sensor_range)
            if s.speed_features:
                # the closing speed of the closest object; on an exact tie in d (measure zero,
                # but defined) the mean over the tied objects
                closest = d[:, discs] == reading[:, None]
                np.einsum("kjib,kjib->kib", closest, closing[:, discs], out=speed, dtype=np.float32)
                speed /= closest.sum(axis=1, dtype=np.float32)
                speed *= sensed
            reading *= sensed  # 0 where nothing is sensed
        features[3 * block] = touch[self._food].any(axis=0)
        features[3 * block + 1] = touch[self._poison].any(axis=0)
        return features.transpose(2, 1, 0).copy()

    def _project(self, rel: np.ndarray, out: np.ndarray) -> np.ndarray:
        """``out[k, j, i, b] = ray_k . rel[:, j, i, b]``, one einsum over the flattened rows.

        Not ``matmul``: that goes to OpenBLAS, whose worker threads busy-wait between calls and
        made this product 50x slower on a busy 2-core machine; einsum runs in the calling thread."""
        k = self.settings.n_sensors
        np.einsum("kc,cq->kq", self.rays, rel.reshape(2, -1), out=out.reshape(k, -1))
        return out

    # -- hand-built scenes and frames -------------------------------------------------------------

    def set_state(self, pursuer_pos, pursuer_vel, food_pos, food_vel, poison_pos, poison_vel) -> np.ndarray:
        """Start a fresh episode from a hand-built scene and return its observation.

        Each argument is ``[n_envs, count, 2]`` (or ``[count, 2]``, the same for every env):
        pursuers ``count = n_agents``, food ``n_evaders``, poison ``n_poison``.
        """
        parts = ((self._pursuers, pursuer_pos, pursuer_vel), (self._food, food_pos, food_vel),
                 (self._poison, poison_pos, poison_vel))
        for discs, pos, vel in parts:
            shape = (self.n_envs, discs.stop - discs.start, 2)
            for rows, value in ((slice(0, 2), pos), (slice(2, 4), vel)):
                value = np.asarray(value, np.float32)
                if value.shape not in (shape, shape[1:]):
                    raise ValueError(f"expected an array of shape {shape} or {shape[1:]}, got {value.shape}")
                self.state[rows, discs] = np.broadcast_to(value, shape).transpose(2, 1, 0)
        self._clear_tallies(slice(None))
        return self._observe(self._contacts())

    def render(self, index: int = 0) -> np.ndarray:
        """``[H, W, 3]`` uint8: pursuers blue, food green, poison red, the obstacle grey, and each
        pursuer's rays drawn up to their food/poison/ally reading or their full range."""
        s = self.settings
        size = s.render_size
        frame = np.full((size, size, 3), 255, np.uint8)
        centres = (np.arange(size, dtype=np.float32) + 0.5) / size
        col, row = centres[None, :], 1.0 - centres[:, None]  # world y points up

        def disc(cx, cy, r, colour):
            frame[(col - cx) ** 2 + (row - cy) ** 2 <= r * r] = colour

        if s.obstacle:
            disc(*OBSTACLE_CENTRE, s.obstacle_radius, (150, 150, 150))
        x = self.state[0:2, :, index]
        if s.render_sensors:
            self._draw_rays(frame, x[:, self._pursuers], index)
        for discs, colour in ((self._food, (40, 170, 60)), (self._poison, (210, 50, 50)),
                              (self._pursuers, (40, 80, 220))):
            for j in range(discs.start, discs.stop):
                disc(x[0, j], x[1, j], s.radius, colour)
        return frame

    def _draw_rays(self, frame: np.ndarray, pursuers: np.ndarray, index: int) -> None:
        s = self.settings
        size, k = s.render_size, s.n_sensors
        feats = self._observe(self._contacts())[index]
        block = 2 * k if s.speed_features else k
        readings = np.stack([feats[:, t * block: t * block + k] for t in range(3)])  # [type, agent, K]
        sensed = np.where(readings > 0, readings, np.inf).min(axis=0)
        length = np.where(np.isfinite(sensed), sensed, s.sensor_range)  # [agent, K]
        steps = np.linspace(0.0, 1.0, size)[:, None, None]
        px = pursuers[0][None, :, None] + steps * length[None] * self.rays[:, 0]
        py = pursuers[1][None, :, None] + steps * length[None] * self.rays[:, 1]
        c, r = np.floor(px * size).astype(int), np.floor((1.0 - py) * size).astype(int)
        inside = (c >= 0) & (c < size) & (r >= 0) & (r < size)
        frame[r[inside], c[inside]] = (170, 170, 200)


register_env(EnvSpec(
    name="waterworld",
    description="Pursuers must catch food together and avoid poison (SISL Waterworld, the paper's variant).",
    settings=WaterworldSettings,
    make_vec=WaterworldVec,
    make_parallel=parallel_view_of(WaterworldVec),
    min_agents=1,
    max_agents=None,
    presets={
        "paper": lambda n: {**PAPER, "n_coop": n},
        "didactic": lambda n: {**PAPER, "scene": "didactic", "n_evaders": 2, "n_poison": 0, "n_coop": 2},
    },
    vectorised=True,
))
