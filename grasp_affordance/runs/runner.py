"""The manipulation training loop: TD3 learns the skill while an initiation learner picks its start states.

One episode: the learner scores every start (the observation each start produces right after its reset and
pregrasp, computed once per candidate set and cached by content: ``grasp_affordance.runs.start_cache``) → a
start is drawn ∝ score → TD3 acts (uniform random actions until ``learning_starts``) and takes one update per
env step → the trajectory goes to the learner (``observe`` + ``update``) → one ``metrics.csv`` row.
Transitions that hold a non-finite value or one larger than ``replay_max_abs`` (a simulation gone wrong) are
kept out of the TD3 replay and counted (``replay_rejected``); such an episode is not shown to the learner.
The run directory records the candidate set's content hash (``inputs.json``): a run refuses to continue,
or to be evaluated, on a candidate file whose content changed. Every ``eval_every`` episodes the
run is evaluated (``eval.csv``) and every ``checkpoint_every`` episodes checkpointed.

The trainer is an ``Experiment`` of the run engine (``grasp_affordance.runs.engine``), which opens or resumes
the run, checkpoints it and stops it on Ctrl-C or SIGTERM. Resume is exact: a checkpoint holds the networks,
optimisers, replay buffer, learner state, counters and every random stream (the runner's, the env's, numpy's,
python's and torch's), and episodes are independent of each other in the env, so N episodes equal N/2
episodes plus a resume to N, metric for metric.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from grasp_affordance import IMPORTED_AT
from grasp_affordance.atomic import write_text_atomic
from grasp_affordance.cache import cache_dir
from grasp_affordance.errors import InputError
from grasp_affordance.initiation import ActionSpec, make_learner, sample_start
from grasp_affordance.learning import TD3, set_torch_threads
from grasp_affordance.runs.checkpoint import terminate_as_interrupt
from grasp_affordance.runs.config import TrainConfig, config_to_dict
from grasp_affordance.runs.engine import Experiment, RunKind, RunResult, restore_latest, run_experiment
from grasp_affordance.runs.evaluation import ActionFunction, Evaluation, evaluate, run_episode
from grasp_affordance.runs.hooks import EpisodeEvent, EvaluationEvent, HookList, RolloutEvent, TrainHooks
from grasp_affordance.runs.protocol import departures
from grasp_affordance.runs.rundir import RunDir, differences
from grasp_affordance.runs.start_cache import cached_start_observations, start_observations_key
from grasp_affordance.runs.task_env import env_config, load_candidates, make_env, resolve_task
from grasp_affordance.runs.updates import Updates

if TYPE_CHECKING:
    from grasp_affordance.grasps.candidates import CandidateSet

RUNNER = "manipulation"
"""The ``runner`` name this loop writes into ``config.json``."""
MANIPULATION = RunKind(RUNNER, TrainConfig, {"clip_targets": False, "torch_threads": 1})
"""The manipulation runs' entry in ``config.json``: runs written before ``clip_targets`` existed trained on
unclipped targets, and before ``torch_threads`` became one per core on 1 thread (``protocol``, ``eval_policy``
and ``tip_forces`` came in at their defaults, what every earlier run did)."""
START_CACHE_DIR = "start_observations"
"""Folder of the run's (and of the machine-wide cache's) start observations, one ``<key>.npy`` per key."""
EVAL_NOISE_STREAM = 0xE7A1
"""Third entry of the evaluation noise's seed (after the run's seed and the episode): keeps it apart from any
other generator seeded by ``(seed, episode)``."""
INPUTS_FILE = "inputs.json"
"""The run's record of what it was started on: the candidate file and its content hash."""


class Trainer(Experiment):
    """Env, agent, replay, learner and counters of one run: its episodes, evaluations and state."""

    def __init__(
        self,
        config: TrainConfig,
        run: RunDir,
        hooks: TrainHooks | None = None,
        candidates: CandidateSet | None = None,
    ) -> None:
        """``hooks`` stay their caller's to close."""
        # robosuite is slow to load, and hrl imports this package without ever building a manipulation task.
        from grasp_affordance.envs import ACTION_DIM, OBS_DIM

        self.config = config
        self.run = run
        self.hooks: TrainHooks = hooks if hooks is not None else HookList([])
        set_torch_threads(config.torch_threads)
        starts, actions, replay, evals = np.random.SeedSequence(config.seed).spawn(4)
        self.rngs = {
            name: np.random.default_rng(s)
            for name, s in (("starts", starts), ("actions", actions), ("replay", replay))
        }
        self.agent = TD3(OBS_DIM, ACTION_DIM, config.td3, seed=config.seed, device=config.device)
        self.updates = Updates(self.agent, self.rngs["replay"])
        """The replay and the TD3 updates (``grasp_affordance.runs.updates``)."""
        self.env = make_env(config, candidates)
        self.candidates: CandidateSet = self.env.unwrapped.candidates  # type: ignore[attr-defined]
        self.candidates_sha256 = self.candidates.content_hash()
        """Content hash of the run's candidate set."""
        self._check_inputs()
        n = len(self.candidates)
        obs_dim = int(np.prod(self.env.observation_space.shape or (1,)))
        act_dim = int(np.prod(self.env.action_space.shape or (1,)))
        if (obs_dim, act_dim) != (self.agent.obs_dim, self.agent.act_dim):
            raise InputError(
                f"the task's spaces are {obs_dim}-D / {act_dim}-D, expected "
                f"{self.agent.obs_dim} / {self.agent.act_dim}"
            )
        self.starts = np.arange(n, dtype=np.int64)
        """Every start's index (what the learners' count bonuses map to their counts)."""
        subset = n if config.eval_starts is None else min(config.eval_starts, n)
        self.eval_starts = np.sort(np.random.default_rng(evals).choice(n, size=subset, replace=False))
        """The starts every evaluation rolls out from (fixed for the run)."""
        self.learner = make_learner(
            config.learner,
            config.optimism,
            (obs_dim,),
            self.agent.actor,
            action=ActionSpec(act_dim),
            seed=config.seed,
            cfg=config.initiation,
            count_keys=self.candidates.grasp_index if config.count_key == "grasp" else None,
            device=config.device,
        )
        self.start_observations = self._start_observations()
        self.episode = 0
        self.total_steps = 0
        self.wall_before_s = 0.0
        self.successes: list[bool] = []
        self.last_eval: dict[str, float | int] | None = None
        self._last_event: EpisodeEvent | None = None
        """The newest episode's event, for the hooks once its checkpoint is written."""
        self._segment_start = time.perf_counter()
        self.startup_s: float | None = None
        """Seconds from this process's import of ``grasp_affordance`` until training could start."""

    # -- set-up -------------------------------------------------------------------------------------------
    def _check_inputs(self) -> None:
        path = self.run.path / INPUTS_FILE
        record = {
            "candidates": self.config.candidates or "<shipped>",
            "candidates_sha256": self.candidates_sha256,
        }
        if not path.is_file():
            write_text_atomic(path, json.dumps(record, indent=2) + "\n")
            return
        try:
            stored = json.loads(path.read_text()).get("candidates_sha256")
        except (OSError, ValueError, AttributeError):
            stored = None
        if stored != self.candidates_sha256:
            raise InputError(
                f"the candidate set of run {str(self.run.path)!r} changed since the run started (content sha256 "
                f"{self.candidates_sha256[:12]}…, the run recorded {str(stored)[:12]}…); restore that file "
                "or start a new run"
            )

    def start(self, episode: int) -> None:
        """Write the run's environment, candidate file and hash into ``config.json`` (``runs.provenance``; the run
        engine adds this session's code version); a run resumed on another environment is refused."""
        environment = config_to_dict(self.env.unwrapped.robosuite_env.config)  # type: ignore[attr-defined]
        stored = self.run.provenance()
        if "environment" in stored and stored["environment"] != environment:
            changed = differences(stored["environment"], environment)
            raise InputError(
                f"run {str(self.run.path)!r} was trained on another environment (changed: {', '.join(changed)}); "
                "continue it with the code it started with, or start a new run"
            )
        self.run.write_provenance(
            {
                **stored,
                "environment": environment,
                "candidates": {
                    "path": self.config.candidates or "<shipped>",
                    "sha256": self.candidates_sha256,
                    "starts": len(self.candidates),
                    "on_moving_part": int(np.sum(self.candidates.on_moving_part)),
                },
            }
        )
        self.startup_s = time.monotonic() - IMPORTED_AT

    def _start_observations(self) -> NDArray[np.float32]:
        # Seeds the env's own generator whether or not the observations are cached (a checkpoint, when there is
        # one, then restores it).
        self.env.reset(seed=self.config.seed)
        env_config = self.env.unwrapped.robosuite_env.config  # type: ignore[attr-defined]
        key = start_observations_key(self.candidates_sha256, self.config.task, env_config)
        n = len(self.candidates)

        def compute() -> NDArray[np.float32]:
            return np.stack([self.env.reset(options={"start": i})[0] for i in range(n)]).astype(np.float32)

        shape = (n, *(self.env.observation_space.shape or ()))
        places = [self.run.path / START_CACHE_DIR, cache_dir(START_CACHE_DIR)]
        return cached_start_observations(key, shape, compute, places)

    @property
    def wall_s(self) -> float:
        """Training wall time over all sessions of the run [s]."""
        return self.wall_before_s + time.perf_counter() - self._segment_start

    def state_dict(self) -> dict[str, Any]:
        """Networks, optimisers, replay, learner and counters (the engine adds the random streams)."""
        return {
            **self.updates.state_dict(),
            "learner": self.learner.state_dict(),
            "total_steps": self.total_steps,
            "wall_s": self.wall_s,
            "successes": list(self.successes),
            "last_eval": self.last_eval,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a checkpoint's state (:meth:`state_dict`, and the ``episode`` the checkpoint was taken at)."""
        self.updates.load_state_dict(state)
        self.learner.load_state_dict(state["learner"])
        self.episode = int(state["episode"])
        self.total_steps = int(state["total_steps"])
        self.wall_before_s = float(state["wall_s"])
        self._segment_start = time.perf_counter()
        self.successes = [bool(s) for s in state["successes"]]
        self.last_eval = state["last_eval"]

    def generators(self) -> dict[str, np.random.Generator]:
        """The runner's streams and the env's."""
        return {**self.rngs, "env": self.env.unwrapped.np_random}

    # -- acting -------------------------------------------------------------------------------------------
    def greedy(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        """The current policy without exploration noise."""
        return self.agent.act(obs, explore=False, rng=self.rngs["actions"])

    def _explore(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        if self.updates.size < self.config.td3.learning_starts:
            shape = self.env.action_space.shape or (1,)
            return self.rngs["actions"].uniform(-1.0, 1.0, size=shape).astype(np.float32)
        return self.agent.act(obs, explore=True, rng=self.rngs["actions"])

    def train_episode(self) -> EpisodeEvent:
        """Run one training episode and learn from it; returns its metrics row and the scores it used."""
        scores = np.asarray(
            self.learner.scores(self.start_observations, starts=self.starts), dtype=np.float64
        )
        probabilities = self.learner.probability(self.start_observations)
        start = sample_start(scores, self.rngs["starts"])
        first_step = self.total_steps
        rejected = 0
        limit = self.config.replay_max_abs

        def learn(
            obs: NDArray[Any], action: NDArray[Any], reward: float, nxt: NDArray[Any], term: bool
        ) -> None:
            nonlocal rejected
            self.total_steps += 1
            if np.isfinite(reward) and within(obs, limit) and within(nxt, limit):
                self.updates.add(obs, action, reward, nxt, term)
            else:
                rejected += 1

        episode = run_episode(self.env, start, self._explore, learn)
        losses = {"critic_loss": [], "actor_loss": [], **self.updates.sync()}
        trajectory = episode.trajectory
        if rejected == 0:
            self.learner.observe(trajectory)
        learner_metrics = self.learner.update()
        self.episode += 1
        self.successes.append(trajectory.success)
        self.hooks.on_rollout(RolloutEvent(self.episode, trajectory, episode.object_qpos, first_step))
        row: dict[str, Any] = {
            "episode": self.episode,
            "start": start,
            "grasp": int(self.candidates.grasp_index[start]),
            "success": trajectory.success,
            "return": episode.ret,
            "length": len(trajectory),
            "score": float(scores[start]),
            "probability": float(probabilities[start]),
            "object_qpos_max": float(episode.object_qpos.max()),
            "total_steps": self.total_steps,
            "replay_rejected": rejected,
        }
        row.update({f"td3_{k}": float(np.mean(v)) if v else float("nan") for k, v in losses.items()})
        row.update({f"learner_{k}": float(v) for k, v in learner_metrics.items()})
        row["wall_s"] = self.wall_s
        return EpisodeEvent(self.episode, row, scores, probabilities)

    def evaluation_policy(self) -> ActionFunction:
        """What acts in an evaluation after the current episode (``config.eval_policy``): the greedy policy, or
        the behaviour policy with noise from a generator seeded by the seed and the episode (so an evaluation
        draws the same noise whenever it is taken, and never from the training streams)."""
        if self.config.eval_policy == "greedy":
            return self.greedy
        rng = np.random.default_rng([self.config.seed, self.episode, EVAL_NOISE_STREAM])
        return lambda obs: self.agent.act(obs, explore=True, rng=rng)

    def evaluate(self, starts: NDArray[np.int64] | None = None) -> Evaluation:
        """Appendix D's evaluation over ``starts`` (default: the run's evaluation starts); changes nothing."""
        chosen = self.eval_starts if starts is None else starts
        return evaluate(self.env, self.evaluation_policy(), self.learner, self.start_observations, chosen)

    def _record_evaluation(self) -> None:
        ev = self.evaluate()
        row: dict[str, Any] = ev.row(self.episode)
        row["train_success_rate"] = float(np.mean(self.successes[-self.config.eval_every :]))
        row["wall_s"] = self.wall_s
        self.run.evals.append([row])
        self.last_eval = row
        self.hooks.on_evaluation(
            EvaluationEvent(self.episode, row, ev.starts, ev.decisions, ev.successes, ev.scores)
        )

    # -- the run -------------------------------------------------------------------------------------------
    def run_episode(self, n: int) -> dict[str, str]:
        """Train episode ``n``, write its row and, when due, evaluate after it."""
        event = self.train_episode()
        self.run.metrics.append([event.row])
        if n % self.config.eval_every == 0 or n == self.config.episodes:
            self._record_evaluation()
        self._last_event = event
        return {"success": f"{np.mean(self.successes[-100:]):.2f}", "steps": str(self.total_steps)}

    def after_episode(self, n: int) -> None:
        """Tell the hooks, once the episode's checkpoint is written."""
        if self._last_event is not None:
            self.hooks.on_episode(self._last_event)

    def summary(self) -> dict[str, Any]:
        """Headline numbers of the run so far."""
        c = self.config
        s = np.asarray(self.successes, dtype=float)
        wall = self.wall_s
        out: dict[str, Any] = {
            "runner": RUNNER,
            "name": c.name,
            "task": c.task,
            "learner": c.learner,
            "optimism": c.optimism,
            "seed": c.seed,
            "episodes": self.episode,
            "total_steps": self.total_steps,
            "wall_s": wall,
            "steps_per_s": self.total_steps / wall if wall > 0 else 0.0,
            "startup_s": self.startup_s,
            "success_rate": float(s.mean()) if len(s) else 0.0,
            "success_rate_last_100": float(s[-100:].mean()) if len(s) else 0.0,
            "success_rate_last_500": float(s[-500:].mean()) if len(s) else 0.0,
            "protocol": c.protocol,
            "departures_from_protocol": departures(c),
        }
        if (last := self.last_eval) is not None:
            out.update({f"eval_{key}": last.get(key) for key in ("accuracy", "true_size", "predicted_size")})
            # Runs evaluated before the score-weighted rate got its name call it success_rate.
            out["eval_score_weighted_success"] = last.get("score_weighted_success", last.get("success_rate"))
            out["eval_episode"] = last["episode"]
        return out

    def close(self) -> None:
        """Close the env."""
        self.env.close()


def within(x: NDArray[Any], limit: float) -> bool:
    """Every entry of ``x`` is finite and at most ``limit`` in magnitude."""
    return bool(np.all(np.abs(x) <= limit))


TrainResult = RunResult
"""What ``train`` returns: the run directory and its summary."""


def train(
    config: TrainConfig,
    out: str | Path,
    resume: bool = False,
    hooks: TrainHooks | None = None,
    progress: bool = False,
    candidates: CandidateSet | None = None,
) -> TrainResult:
    """Train a run into ``out`` (a new run directory, or the one to continue with ``resume``) through the run
    engine (``runs.engine.run_experiment``).

    The candidate set and every setting are checked before the run directory is written. ``hooks`` are closed
    when this returns or raises, whatever happened. ``candidates``: the set of
    ``config.candidates`` when the caller has read it already (read once per command), else it is read here.
    """
    try:
        # A stop while the candidates load unwinds too (the engine holds its own while the run starts).
        with terminate_as_interrupt():
            # Loaded and checked before the run directory is made, so that bad input leaves nothing behind.
            if candidates is None:
                candidates = load_candidates(config)
            resolved = resolve_task(config, candidates)
            env_config(resolved)
            return run_experiment(
                MANIPULATION,
                resolved,
                out,
                resume,
                lambda run: Trainer(resolved, run, hooks, candidates),
                progress,
            )
    finally:
        if hooks is not None:
            hooks.close()


def _candidates_seen_from_the_run(config: TrainConfig, run: RunDir) -> CandidateSet | None:
    """The run's candidate set when its config names a relative file the current folder lacks: the file as seen
    from the nearest folder above the run that holds it (the path was stored relative to where the run was made,
    a campaign's folder, say). ``None``: load it as named. The run's recorded hash still checks the set."""
    if not config.candidates or Path(config.candidates).is_absolute() or Path(config.candidates).exists():
        return None
    for folder in run.path.resolve().parents:
        if (folder / config.candidates).is_file():
            # Imported here, as in task_env.load_candidates: the grasp pipeline is slow to load.
            from grasp_affordance.grasps.candidates import CandidateSet

            return CandidateSet.load(folder / config.candidates)
    return None


def load_trainer(path: str | Path) -> Trainer:
    """A run's trainer restored from its newest checkpoint, for evaluating or ranking it now (from any folder:
    a relative candidate path is also looked for above the run)."""
    run = RunDir.open(path)
    config = MANIPULATION.stored(run)
    trainer = Trainer(config, run, candidates=_candidates_seen_from_the_run(config, run))
    try:
        if restore_latest(trainer, run) == 0:
            raise InputError(f"run {str(path)!r} has no checkpoint yet")
    except BaseException:
        trainer.close()
        raise
    return trainer


def train_job(config: TrainConfig, out: Path) -> dict[str, Any]:
    """Sweep run function: start the run at ``out``, or resume it when it exists."""
    return train(config, out, resume=RunDir(out).exists).summary


__all__ = [
    "INPUTS_FILE",
    "MANIPULATION",
    "RUNNER",
    "START_CACHE_DIR",
    "TrainResult",
    "Trainer",
    "load_trainer",
    "train",
    "train_job",
]
