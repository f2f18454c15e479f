"""The planning agent: plan with the schemas, execute, and replan only when the plan breaks.

Each decision is the paper's procedure (:meth:`Problem.decide`): the soonest reachable positive
reward, then the fewest penalties keeping it; with no reward in reach, avoid the earliest
penalties. The plan is executed frame by frame. When the observed state departs from the imagined
one (the stochastic paddle slips, the model was wrong about something irrelevant), the rest of
the plan is first rolled forward with ``predict`` from the new state — cheap — and kept if it
still gets its reward at the planned step; otherwise, or when the plan runs out, the agent
replans (DESIGN §7). Beyond the paper, a decision with no reward in reach may aim past the
horizon (:meth:`PlanningAgent.aim_plan`), take the paddle to where the next ball appears
(:meth:`PlanningAgent.centre_plan`) or, on a state seen before, leave the loop the game is in
(:meth:`PlanningAgent.loop_break_plan`).
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field
from fractions import Fraction
from functools import cache

import numpy as np

from schemalang.agent.aiming import AIM_MOVES, aim_candidates, fastest, hit_rate
from schemalang.network import Network
from schemalang.solver.plan import Budget, Planner, Status
from schemalang.solver.rollout import (
    FiringsTracker,
    Imagination,
    KeptRollouts,
    Trajectory,
    rollout,
)
from schemalang.solver.sat import DEFAULT_SOLVER
from schemalang.solver.work import WorkBudget


@dataclass
class AgentStats:
    decisions: int = 0
    kept_after_departure: int = 0
    recalled: int = 0  # replans that took the decision made before from the same state
    timeouts: int = 0
    plan_time: float = 0.0
    decision_times: list[float] = field(default_factory=list)


AIM = 130  # steps a play aims ahead, beyond the horizon: a brick hit after the paddle's catch
# nominal seconds of work per decision: Juggling's three balls gained 0.53 a game over 1 (30
# paired games, 1.06 of the time), the brick columns' decisions rarely reach either (README)
DECISION_BUDGET = 2.0
# What a plan keeps in the network's sight, second to penalties (e.g. ("ball",)): off by
# default, since ("ball",) scored lower on all six columns of the protocol's games (README)
VANISHING: tuple[str, ...] = ()


class PlanningAgent:
    """Chooses actions (indices into the network's actions) for observed entity states."""

    WAIT_AFTER_TIMEOUT = 4  # frames before asking again when a decision gave no plan
    LOOK_AGAIN = 0.5  # with no reward in sight, the share of the plan played before looking again

    def __init__(
        self,
        network: Network,
        *,
        horizon: int = 50,
        solver: str = DEFAULT_SOLVER,
        decision_budget: float | None = DECISION_BUDGET,
        wall_clock: bool = False,
        epsilon: float = 0.0,
        seed: int = 0,
        aim: int = 0,
        vanishing: tuple[str, ...] = VANISHING,
    ):
        """``decision_budget`` is in nominal seconds of work (:mod:`solver.work`), so that
        the same seed plays the same game on any machine under any load; with ``wall_clock``
        it is in seconds of elapsed time instead (None: no budget). With ``aim`` (steps, 0:
        off), a plan that reaches no reward within the horizon is replaced by a simple one
        that the network foresees hitting bricks faster over ``aim`` steps (:meth:`aim_plan`).
        ``vanishing``: attributes whose disappearing unrewarded from the network's imagination
        the planner keeps to the fewest steps, second to penalties (the network does not know
        what the ball does there, so a plan that leads it there may lose it). Only the
        decisions see it: keeping a plan after a departure and looking again go by rewards
        and penalties alone (replanning on vanishings too played Standard worse)."""
        self.network = network
        self.planner = Planner(network, horizon=horizon, solver=solver, vanishing=vanishing)
        self.decision_budget = decision_budget
        self.wall_clock = wall_clock
        self.epsilon = epsilon
        self.aim = aim
        self.rng = np.random.default_rng(seed)
        self.positive = network.reward_values > 0
        self.negative = network.reward_values < 0
        self.stats = AgentStats()
        # every unrolling and rollout starts from the firings of the state it is asked from
        self._tracker = FiringsTracker(network)
        self.reset()

    def reset(self) -> None:
        """Forget the plan (a new episode)."""
        self._plan: list[int] = []
        self._imagined: Trajectory = Trajectory(np.zeros(0, dtype=bool))
        self._imagined_at = 0  # the imagined state the next observation should equal
        self._goal_step: int | None = None  # actions until the planned reward
        self._penalty_ahead: list[bool] = []  # per step left in the plan: a penalty imagined
        self._replan_in: int | None = None  # frames until a scheduled look ahead
        self._seen: set[bytes] = set()  # digests of the states observed this episode
        self._looping = False  # the state just observed was observed before
        self._digest = b""  # of the state just observed
        # (digest, looping) -> the decision made there: see _replan
        self._decided: dict[tuple[bytes, bool], tuple[tuple[int, ...], int | None, bool]] = {}

    @property
    def plan(self) -> tuple[int, ...]:
        """The actions still planned, next first."""
        return tuple(self._plan)

    @property
    def reward_due(self) -> int | None:
        """Actions until the positive reward the plan is for (None: it avoids penalties)."""
        return self._goal_step

    # ------------------------------------------------------------------ acting
    def act(self, state: np.ndarray) -> int:
        if self.epsilon and self.rng.random() < self.epsilon:
            self._plan = []  # exploring breaks the plan
            return int(self.rng.integers(len(self.network.actions)))
        if self._seen_before(state):
            self._plan, self._looping = [], True  # what the plan does next, it did before
        if self._replan_in == 0 or not self._plan_still_holds(state):
            self._replan(state)
        if not self._plan:
            return 0
        action = self._plan.pop(0)
        self._penalty_ahead.pop(0)
        self._imagined_at += 1
        if self._replan_in is not None:
            self._replan_in -= 1
        if self._goal_step is not None:
            self._goal_step -= 1
            if self._goal_step < 1:  # reached: what follows was only planned to avoid penalties
                self._goal_step = None
        return action

    def _plan_still_holds(self, state: np.ndarray) -> bool:
        if not self._plan:
            return False
        if self._imagined.matches(self._imagined_at, state):
            return True
        # departed: does the rest of the plan still do as well from here?
        n = len(self._plan)
        states, rewards = self._imagine(state, self._plan)
        if self._goal_step is not None and not rewards[self._goal_step - 1][self.positive].any():
            return False
        penalty_ahead = [bool(r[self.negative].any()) for r in rewards[:n]]
        if sum(penalty_ahead) > sum(self._penalty_ahead):  # the ones taken already don't count
            return False
        self._penalty_ahead = penalty_ahead
        self._imagined, self._imagined_at = states.head(n), 0
        if self._replan_in is not None:  # what comes after the plan may have come nearer
            self._replan_in = min(self._replan_in, self._until_in_sight(n, rewards))
        self.stats.kept_after_departure += 1
        return True

    def _replan(self, state: np.ndarray) -> None:
        """Decide from ``state`` and take the decision as the plan to execute.

        A decision depends on the state and on whether it was seen before, nothing else (its
        budget counts work, not time), so a state seen again gets the decision made there,
        recalled: a ball in an orbit that nothing changes (MiddleWall's pocket between the
        wall and the bricks) shows the same states for the rest of the game, and deciding
        afresh took 310 of a 320-second game (2026-12-21; recalled: the same actions)."""
        key = (self._digest, self._looping)
        decided = self._decided.get(key)
        if decided is None:
            decided = self._decided[key] = self._decide(state)
        else:
            self.stats.recalled += 1
        plan, self._goal_step, answered = list(decided[0]), decided[1], decided[2]
        self._looping = False
        states, rewards = self._imagine(state, plan)
        self._penalty_ahead = [bool(r[self.negative].any()) for r in rewards[: len(plan)]]
        self._replan_in = None
        if self._goal_step is None and answered:
            # No reward in sight: look again halfway, for one may have come into the horizon,
            # or sooner (see below). The whole plan is kept meanwhile, so that a departure is
            # checked against the penalties it avoids beyond that point too.
            halfway = max(1, int(len(plan) * self.LOOK_AGAIN))
            self._replan_in = min(halfway, self._until_in_sight(len(plan), rewards))
        self._plan = plan
        self._imagined, self._imagined_at = states.head(len(plan)), 0

    def _decide(self, state: np.ndarray) -> tuple[tuple[int, ...], int | None, bool]:
        """A decision from ``state``: (the plan, actions until its reward or None, whether the
        planner answered with actions)."""
        start = time.perf_counter()
        result = self.planner.decide(
            state, timeout=self._budget(1.0), firings=self._tracker.at(state)
        )
        if result.status is Status.TIMEOUT:
            self.stats.timeouts += 1
        if result.status is Status.TIMEOUT and not result.actions:
            # out of time with nothing to show: look half as far, which is much cheaper (the
            # unknown region grows with every step), rather than stand still and ask again
            result = self.planner.decide(
                state,
                horizon=max(1, self.planner.horizon // 2),
                timeout=self._budget(0.5),
                firings=self._tracker.at(state),
            )
        elapsed = time.perf_counter() - start
        self.stats.decisions += 1
        self.stats.plan_time += elapsed
        self.stats.decision_times.append(elapsed)
        names = self.network.actions
        plan = [names.index(a) for a in result.actions]
        goal = result.step if result.reachable and result.step is not None else None
        if not plan:  # no answer in time: the first action (noop) for a few frames
            plan = [0] * self.WAIT_AFTER_TIMEOUT
        if goal is None and self.aim:
            aimed = self.aim_plan(state, plan)
            if aimed is not None:
                plan, goal = aimed, len(aimed)
        if goal is None and result.unavoidable:
            plan = self.centre_plan(state, plan) or plan
        if goal is None and self._looping:
            plan = self.loop_break_plan(state, plan) or plan
        return tuple(plan), goal, bool(result.actions)

    AIM_MOVES = AIM_MOVES

    def aim_plan(self, state: np.ndarray, plan: list[int]) -> list[int] | None:
        """Aiming beyond the horizon, for a plan that reaches no reward within it: of the plan
        and of the plans "one action k times (``AIM_MOVES``), then idle", the one that hits
        bricks fastest — the most rewarded steps per step over ``aim`` steps or up to the
        first penalty (the paddle idle, the ball's return) — as a plan up to its first reward,
        a move provided moving once less or once more takes no penalty before that reward.
        If none hits any but the plan loses the ball beyond the horizon, the move that keeps it
        longest, up to where the plan loses it (the network may lose the ball from its
        imagination after a catch it has no bounce for, and a ball kept is worth more than
        none); else None. That plan is held like a reward plan, to its last step: a departure
        replans it. Juggling's three balls depart from the imagined ones every frame, and
        keeping the plan instead while it took no more penalties (looking again halfway) made
        its decisions three times fewer and lost a ball more a game (the full protocol's 15
        games, 2026-12-21: −3.33 against −2.27); keeping it while the rest of the plan, rolled
        forward, still kept every ball as long as promised lost more (the same games,
        2026-12-22: −3.40, three of them −8, −6, −5, in a quarter of the time).

        The rate, not the soonest brick: a ball sent up slowly (|vy| 1) may meet its brick
        a little sooner but takes twice as long to come back, and one sent into a side or a
        corner may hit two. The plan itself, when it is the best, is returned too: committed
        to its brick, it is kept while it still gets there, where a plan with no reward in
        sight is decided afresh halfway and the new one may catch the ball elsewhere.

        Only tried where the actions matter soon: where the plan, idling and the longest moves,
        played for a horizon, meet different first rewards or penalties (a ball falling towards
        the paddle, not one rising towards the bricks), or, where none of them meets any within
        the horizon, played for the aim: a ball falling from afar towards a raised paddle has
        its catch decided some 20 steps before the floor, where the penalty comes into the
        horizon, and the paddle may need 40 steps to get there."""
        imagination = Imagination(self.network, state, self._tracker.at(state))
        noop = self._noop
        moves = [a for a in range(len(self.network.actions)) if a != noop]
        longest, horizon = max(self.AIM_MOVES), self.planner.horizon
        reach = max(self.aim, horizon)
        # every question the aim asks of a candidate answered from one rollout of it
        kept = KeptRollouts(imagination, noop, reach, self.negative)

        def played(
            actions: list[int], limit: int, until: bool | np.ndarray, keep: bool = False
        ) -> list[np.ndarray]:
            """The rewards per step of ``actions`` then idling, up to ``limit`` steps."""
            return kept.play(actions, limit, until, keep)

        def first_event(
            actions: list[int], limit: int, keep: bool = False
        ) -> tuple[int, bool] | None:
            """(step, positive) of the first reward or penalty of ``actions`` then idling."""
            rewards = played(actions, limit, True, keep)
            if not rewards or not rewards[-1].any():
                return None
            last = rewards[-1]
            return len(rewards), bool(last[self.positive].any() and not last[self.negative].any())

        def outcome(actions: list[int]) -> tuple[tuple[Fraction, int] | None, int | None]:
            """Of ``actions`` then idling, up to the first penalty or ``aim`` steps: (rewarded
            steps per step, the first one), None if no step is rewarded; and the penalty's
            step, None if none is taken."""
            rewards = played(actions, self.aim, self.negative, keep=True)
            if not rewards:
                return None, None
            table = np.array(rewards)  # one array, not two numpy calls a step
            rate = hit_rate(table[:, self.positive].any(1) & ~table[:, self.negative].any(1))
            penalty = len(rewards) if table[-1, self.negative].any() else None
            return rate, penalty

        base = first_event(plan, reach, keep=True)

        def matters(limit: int) -> bool:
            """Whether the plan, idling and the longest moves meet different first events
            within ``limit`` steps."""
            probes = {first_event([a] * longest, limit, keep=True) for a in [noop, *moves]}
            return len(probes | {base if base and base[0] <= limit else None}) > 1

        soon = base is not None and base[0] <= horizon  # the same event soon, whatever is done
        if not matters(horizon) and (soon or not matters(reach)):
            return None

        def robust(action: int, k: int, step: int) -> bool:
            """Whether moving once less and once more takes no penalty before ``step``: the
            paddle may slip by a pixel, and a plan that only just catches the ball then fails."""
            near = [[action] * (k - 1), [action] * (k + 1)] if k else [[a] for a in moves]
            return all(not (event := first_event(n, step)) or event[1] for n in near)

        planned, lost = outcome(plan)
        hits = self._hits_possible(state)
        if planned is None and lost is None and not hits:
            return None  # what the candidates would be played for: none hits, none is needed
        candidates = aim_candidates(noop, moves, self.AIM_MOVES)
        outcome_of = cache(lambda action, k: outcome([action] * k))
        chosen = None
        if hits:  # else every rate is None
            # every candidate played before any is tested: the order their rollouts share best
            rates = [outcome_of(action, k)[0] for action, k in candidates]
            found = fastest(candidates, rates, robust, planned[0] if planned else Fraction(0))
            if found is not None:
                (action, k), first = found
                chosen = [action] * k
        if chosen is None and planned is not None:  # the plan's own catch is the best: kept
            chosen, first = plan, planned[1]
        if chosen is None and lost is not None:
            # nothing hits a brick (the network may lose the ball after the catch, where it
            # knows no bounce), but the plan loses the ball beyond the horizon: the move that
            # keeps it longest, up to the step the plan would lose it at
            latest = lost
            for action, k in candidates:
                if latest > self.aim:
                    break  # one keeps it over the whole aim: no later one can keep it longer
                _, penalty = outcome_of(action, k)
                survives = self.aim + 1 if penalty is None else penalty
                if survives > latest and robust(action, k, lost + 1):
                    latest, chosen, first = survives, [action] * k, lost
        if chosen is None:
            return None
        return (chosen + [noop] * first)[:first]

    def _hits_possible(self, state: np.ndarray) -> bool:
        """Whether the network may foresee a positive reward from ``state`` at all (Juggling,
        with no brick, never does: a quarter of its aims had the plan keep every ball, and
        rolled out every candidate to find none hitting anything)."""
        return bool(self.network.possible_rewards(state)[self.positive].any())

    def centre_plan(self, state: np.ndarray, plan: list[int]) -> list[int] | None:
        """With a ball lost for certain and nothing to aim at: the plan that moves the paddle
        to the middle and idles, if it takes no more penalties than ``plan`` within the
        horizon. The ball respawns near the middle, 40 px above the floor, out of the
        network's sight (a random draw); from the side of the screen it is out of reach again
        (Standard, 2026-12-21: two of a game's three balls). None where the paddle is there
        already, the network has no paddle or no left and right, or the move costs a penalty."""
        names = self.network.actions
        paddle = [i for i, a in enumerate(self.network.attributes) if a.startswith("paddle")]
        if not paddle or not {"left", "right"} <= set(names):
            return None
        target = state.shape[-1] / 2

        def centre(s: np.ndarray) -> float | None:
            cols = np.flatnonzero(s[paddle].any(axis=(0, 1)))
            return (cols[0] + cols[-1]) / 2 if cols.size else None

        now = centre(state)
        if now is None or abs(now - target) <= 2:
            return None
        move = names.index("right" if now < target else "left")
        states, _ = self._imagine(state, [move] * max(self.AIM_MOVES))
        for steps in range(1, len(states)):
            there = centre(states[steps])
            if there is None:  # the network loses the paddle: it cannot say where it goes
                return None
            if abs(there - target) <= 1 or (there - target) * (now - target) < 0:
                break
        else:
            return None
        horizon = self.planner.horizon
        centred = [move] * steps + [self._noop] * max(0, horizon - steps)

        def penalties(actions: list[int]) -> int:
            _, rewards = self._imagine(state, actions)
            return sum(bool(r[self.negative].any()) for r in rewards[:horizon])

        return centred if penalties(centred) <= penalties(plan) else None

    def loop_break_plan(self, state: np.ndarray, plan: list[int]) -> list[int] | None:
        """For a game in a loop — ``state`` observed before, nothing to aim at — the shortest
        move (``AIM_MOVES``, then idling) that changes what the network foresees and takes no
        more penalties than ``plan`` over the aim (or the horizon); None if there is none.

        A state seen again means the game goes round for ever if the agent does what it did:
        on MiddleWall, a ball flying straight up and down a cleared column off the paddle's
        centre (2026-12-21: 1,500 frames of a game; moving the paddle a pixel sends it
        diagonally, towards bricks 200 steps away, beyond the aim). The network foresees no
        brick either way, so only a rule can say that the loop is worth leaving."""
        noop = self._noop
        moves = [a for a in range(len(self.network.actions)) if a != noop]
        limit = max(self.aim, self.planner.horizon)
        firings = self._tracker.at(state)

        def played(actions: list[int]):
            idle = [noop] * (limit - len(actions))
            return rollout(self.network, state, actions + idle, firings.copy())

        def penalties(rewards: list[np.ndarray]) -> int:
            return sum(bool(r[self.negative].any()) for r in rewards)

        allowed = penalties(played(plan[:limit])[1])
        idle_states, _ = played([])
        for k in (k for k in self.AIM_MOVES if k <= limit):
            for action in moves:
                states, rewards = played([action] * k)
                if penalties(rewards) <= allowed and not np.array_equal(states[k], idle_states[k]):
                    return [action] * k + [noop] * max(0, self.planner.horizon - k)
        return None

    def _seen_before(self, state: np.ndarray) -> bool:
        """Whether ``state`` was observed before this episode (and remember it)."""
        # sha256, not blake2b: 0.20 ms against 0.45 for a Standard frame's 217 kB of bits
        self._digest = digest = hashlib.sha256(np.packbits(state).tobytes()).digest()
        if digest in self._seen:
            return True
        self._seen.add(digest)
        return False

    @property
    def _noop(self) -> int:
        names = self.network.actions
        return names.index("noop") if "noop" in names else 0

    def _budget(self, share: float) -> Budget:
        """A share of the decision budget, in work unless the agent plays by the clock."""
        if self.decision_budget is None:
            return None
        seconds = share * self.decision_budget
        return seconds if self.wall_clock else WorkBudget(seconds)

    def _imagine(self, state: np.ndarray, plan: list[int]):
        """The network's rollout of ``plan`` from ``state`` and then of idling for another
        horizon: states and rewards per step."""
        idle = [self._noop] * self.planner.horizon
        return self.planner.imagine(state, plan + idle, self._tracker.at(state))

    def _until_in_sight(self, n: int, rewards: list[np.ndarray]) -> int:
        """Frames until the first reward or penalty the network foresees after the ``n``
        planned steps (idling after the plan) comes inside the horizon: a decision then has
        the whole horizon to act on it (a ball falling from the bricks reaches the floor a
        little more than 40 steps later), where one at the fixed halfway point may be late."""
        for t in range(n, len(rewards)):
            if rewards[t].any():  # at step t + 1 from now
                return max(1, t + 1 - self.planner.horizon)
        return len(rewards)
