"""``AccuracyConfig``: everything one run of Algorithm 1 depends on (stored in the run's ``config.json``)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Literal

from grasp_affordance.errors import InputError
from grasp_affordance.initiation import ClassifierConfig, IVFConfig, LearnerConfig, WeightedConfig
from grasp_affordance.learning.networks import EncoderConfig
from grasp_affordance.vocabulary import check_one_of
from hrl.accuracy.initiation import METHODS, OPTIMISMS
from hrl.fourrooms.domain import FourRoomsConfig
from hrl.montezuma.config import MontezumaConfig
from hrl.rainbow.agent import RainbowConfig

EnvName = Literal["fourrooms", "montezuma"]
ENVS: tuple[EnvName, ...] = ("fourrooms", "montezuma")
DEFAULT_ROLLOUT_BATCH: dict[str, int] = {"fourrooms": 2048, "montezuma": 64}
"""Rollouts held at once: a whole FourRooms sweep (tiny states); Montezuma pixel rollouts hold 201 stacks each."""


def paper_initiation() -> LearnerConfig:
    """Initiation settings of the accuracy experiments.

    Paper: gestation 5, IVF threshold 0.5, ``V(s) = Q(s, π(s))``. The weighted classifier uses the two-sided
    Eq. 1 (positives weighted by ``V``, negatives by ``1 − V``), as the authors' accuracy runs did: Table 2's
    policy-improvement prior belongs to the TD3 experiments, and the accuracy code's flag changed a tensor
    it never returned. With 1-epoch refits from scratch the prior (positives at weight 1) tilts the nearly
    constant output above 0.5 whenever V on negatives is above 0 (measured: predicted size 0.92 against a
    true size near 0.3 on FourRooms).
    The IVF's γ is the authors' 0.99, not the paper's timescale 1: the option horizon is not terminal (the
    IVF does not see the time left), and with γ = 1 a failed rollout that times out bootstraps
    ``V(s_T) = V(s_{T−1})``, so nothing ever pulls V towards 0 (measured: predicted size 1.0 against a true
    size of 0.1 after 3 FourRooms sweeps). ``ivf.gamma = 1`` restores the paper's value.
    Authors' code where the paper is silent: the IVF learns after 1024 transitions and takes
    ``clamp(n, 500, 5000) // 4`` steps per sweep; classifiers keep the last 10 positive and 10 negative
    trajectories, are re-created at every refit and train 1 epoch (batch 32, lr 1e-3) on ``s_1 .. s_T``;
    the networks are the authors' small ones (FC 128 heads; for images the 16/32-channel DQN torso).
    """
    head = (128,)
    return LearnerConfig(
        classifier=ClassifierConfig(
            hidden=head,
            examples="next_states",
            max_positive_trajectories=10,
            max_negative_trajectories=10,
            reinitialize=True,
            epochs=1,
            batch_size=32,
            lr=1e-3,
            threshold=0.5,
        ),
        ivf=IVFConfig(
            hidden=head,
            gamma=0.99,
            timeout_terminal=False,
            threshold=0.5,
            learning_starts=1024,
            updates_per_transition=0.25,
            min_updates=125,
            max_updates=1250,
            discrete_readout="policy",
        ),
        weighted=WeightedConfig(improvement_prior=False),
        gestation_period=5,
        bonus_scale=1.0,
    )


def default_optimism(env: str, method: str) -> str:
    """The paper's Figure 2 setting: competence progress for the IVF-based methods in Montezuma (the paper says
    the optimistic IVF is necessary there), none elsewhere (FourRooms, and every binary classifier, which takes
    no bonus).

    The IVF itself keeps the paper's reading ``V = Q(s, π(s))`` and threshold 0.5 in both domains, where the
    authors' code read ``max_a Q`` and their good Montezuma runs thresholded at 0.4. Measured on symbolic
    Montezuma (20 starts × 5 options, competence on, 500 policy updates per sweep): with ``max_a Q`` and 0.4
    the predicted set held every start for 32 sweeps against a true size of 0.07-0.15 (so the accuracy was the
    true size); with ``Q(s, π(s))`` and 0.5 it followed the true set from sweep 10 on (predicted 0.08-0.18
    against 0.04-0.12, accuracy 0.79-0.92, never empty). ``--ivf-readout max --threshold 0.4`` gives the
    authors' code.
    """
    return "competence" if env == "montezuma" and method != "binary" else "none"


def encoders_for(initiation: LearnerConfig, images: bool) -> LearnerConfig:
    """``initiation`` with the authors' encoders for the input kind: the small DQN torso for images, an MLP
    (256) for vectors. Encoders already set to something other than the default are kept."""
    default = EncoderConfig()
    enc = (
        EncoderConfig(kind="cnn", cnn_layers=((16, 8, 4), (32, 4, 2)), cnn_features=256)
        if images
        else EncoderConfig(kind="mlp", hidden=(256,))
    )
    ivf = initiation.ivf
    clf = initiation.classifier
    if ivf.encoder == default:
        ivf = replace(ivf, encoder=enc)
    if clf.encoder == default:
        clf = replace(clf, encoder=enc)
    return replace(initiation, ivf=ivf, classifier=clf)


@dataclass(frozen=True)
class AccuracyConfig:
    """One accuracy/size run (Algorithm 1) of one initiation method on one domain."""

    env: EnvName = "fourrooms"
    """Domain: ``fourrooms`` or ``montezuma``."""
    method: str = "ivf"
    """Initiation learner: ``binary`` (baseline classifier), ``ivf`` (thresholded IVF), ``weighted`` (Eq. 1)."""
    optimism: str = "none"
    """``competence`` adds the competence-progress bonus (to the decision for ``ivf``, to the Eq. 1 values for
    ``weighted``); the paper's Figure 2 used it for both, Figure 9 ablates it."""
    seed: int = 0
    """Seeds every network and random stream of the run."""
    episodes: int = 1001
    """Sweeps over all start states × options (the authors ran 1001). A resumed run may raise it."""
    fourrooms: FourRoomsConfig = field(default_factory=FourRoomsConfig)
    """FourRooms settings (used when ``env`` is ``fourrooms``)."""
    montezuma: MontezumaConfig = field(default_factory=MontezumaConfig)
    """Montezuma settings (used when ``env`` is ``montezuma``)."""
    rainbow: RainbowConfig = field(default_factory=RainbowConfig)
    """The shared goal-conditioned option policy."""
    initiation: LearnerConfig = field(default_factory=paper_initiation)
    """Initiation learner settings; encoders left at their default are replaced by the domain's."""
    hindsight: bool = True
    """Also give the policy and the IVF each executed trajectory relabelled with its final state as goal."""
    rollout_batch: int | None = None
    """Rollouts kept in memory and run in lock-step per policy call; ``None``: ``DEFAULT_ROLLOUT_BATCH`` of the
    domain (a speed and memory knob: results do not depend on it)."""
    checkpoint_every: int = 10
    """Write a checkpoint every this many episodes (and after the last)."""
    keep_checkpoints: int = 1
    """Newest checkpoints kept on disk."""
    snapshot_every: int = 10
    """Save every start's initiation decision, score and IVF value for each option after episode 1 and every
    this many episodes (``initiation/ep_*.npz``, read by Figure 11)."""
    torch_threads: int = 1
    """Torch intra-op threads."""
    memory_budget_gib: float = 8.0
    """Memory the run's stored experience may take at its largest [GiB]: the policy's and the IVF's replay
    buffers full, the classifiers' example deques full, one rollout batch, and the copy of buffers and deques
    a checkpoint makes (``hrl.accuracy.memory``; networks and the interpreter are not counted). With frame
    replay (the default) 8 GiB holds the paper's 3e5 + 1e5 pixel Montezuma rows with pools of 468k frames in
    all (weighted); rows stored whole (70.6 kB each) would need ~79 GiB. A run whose configured buffers do not fit raises
    InputError."""
    frame_replay: bool = True
    """For image observations, store each distinct frame once (``FrameReplayBuffer``): the configured row
    capacities are kept and the frame pools are sized to ``memory_budget_gib``, the oldest rows giving way when
    a pool is full. False stores ``s`` and ``s'`` of every row whole (then ``size_replay_to_budget`` applies)."""
    size_replay_to_budget: bool = True
    """Rows stored whole (``frame_replay`` False, image observations): cap both replay capacities at the
    largest equal size that fits ``memory_budget_gib`` (the capacities used are in the summary's ``memory``);
    False uses the configured ``buffer_size`` values as they are. Vector observations always use the
    configured ones."""

    def __post_init__(self) -> None:
        check_one_of("env", self.env, ENVS)
        check_one_of("method", self.method, METHODS)
        check_one_of("optimism", self.optimism, OPTIMISMS)
        if self.method == "binary" and self.optimism != "none":
            raise InputError("competence progress needs an IVF: use it with method 'ivf' or 'weighted'")
        if self.seed < 0:
            raise InputError(f"seed must be >= 0, got {self.seed}")
        for name in ("episodes", "checkpoint_every", "keep_checkpoints", "snapshot_every", "torch_threads"):
            if getattr(self, name) < 1:
                raise InputError(f"{name} must be >= 1, got {getattr(self, name)}")
        if self.rollout_batch is not None and self.rollout_batch < 1:
            raise InputError(f"rollout_batch must be None or >= 1, got {self.rollout_batch}")
        if not self.memory_budget_gib > 0:
            raise InputError(f"memory_budget_gib must be > 0 [GiB], got {self.memory_budget_gib}")

    @classmethod
    def paper(cls, env: EnvName, method: str, optimism: str | None = None, **settings: Any) -> AccuracyConfig:
        """The paper's run of ``method`` on ``env``: unless ``optimism`` is given, its Figure 2 optimism
        (:func:`default_optimism`). ``settings`` are the other fields."""
        return cls(env=env, method=method, optimism=optimism or default_optimism(env, method), **settings)

    @property
    def name(self) -> str:
        """``<env>_<obs>_<method>_<optimism>_s<seed>``."""
        obs = self.fourrooms.obs if self.env == "fourrooms" else self.montezuma.obs
        return f"{self.env}_{obs}_{self.method}_{self.optimism}_s{self.seed}"


__all__ = [
    "DEFAULT_ROLLOUT_BATCH",
    "ENVS",
    "AccuracyConfig",
    "EnvName",
    "default_optimism",
    "encoders_for",
    "paper_initiation",
]
