"""Training configurations: TOML files in which every hyperparameter is named.

A config has top-level keys (:data:`TOP_KEYS`) and the tables ``[env]`` (keyword
arguments of ``gymnasium.make("cable_envs/GantryTransport-v0")``), ``[algo_kwargs]``
(keyword arguments of the SB3 algorithm class), ``[policy]``, ``[normalize]``, ``[eval]``,
``[pretrain]`` (an optional behaviour-cloning warm start), ``[soup]`` (averaging several
RL fine-tunes of that start) and ``[checkpoint]``. An
unknown key, a wrong type or a bad value is an error naming the file and the key.
:func:`dump_config` writes the resolved config back as TOML.
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib
from cable_envs.envs.config import EnvConfig
from training.base.algos import ALGORITHMS, check_algo_kwargs
from training.base.errors import ConfigError
from training.base.paths import resolve_policy_file
from training.protocol.eval_sets import parse_eval_trajectory
from training.protocol.seeds import MAX_DEMOS, REPORT_ONLY, TEAM_SEED_RANGES

if TYPE_CHECKING:
    from agents import Planner

__all__ = ["CONFIG_DIR", "MODES", "ConfigError", "TrainConfig", "dump_config", "expert_planner",
           "load_config"]

CONFIG_DIR = Path(__file__).parent.parent / "configs"
MODES = ("single", "shared", "independent")  #: centralised; parameter-shared; one policy each
#: [env] keys of transport_v0 alone (the single-agent env has no such option)
MULTI_AGENT_ENV_KEYS = ("describe",)
#: what DAgger's labels head for ([pretrain] dagger_labels)
DAGGER_LABELS = ("plan", "refined")


@dataclass
class PolicyConfig:
    net_arch: list[int] = field(default_factory=lambda: [128, 128])
    #: the actor's hidden layers if they differ from net_arch (which the critic keeps): the
    #: critic only trains, the actor makes every decision, so a small actor is a fast policy
    actor_arch: list[int] = field(default_factory=list)
    activation: str = "tanh"  #: tanh or relu
    log_std_init: float = 0.0  #: PPO: initial log std of the Gaussian actions


@dataclass
class NormalizeConfig:
    obs: bool = True  #: running mean/std of observations (SB3 VecNormalize), saved with the run
    clip_obs: float = 10.0


@dataclass
class EvalConfig:
    every: int = 100_000  #: timesteps between evaluations
    trajectories: list[str] = field(default_factory=lambda: ["validation:0", "validation:1",
                                                             "validation:2"])


@dataclass
class PretrainConfig:
    demos: int = 0  #: expert trajectories for a behaviour-cloning warm start; 0: none
    expert: str = "dp"  #: a planner name (agents.PLANNERS)
    dp_points: int = 21  #: grid of the DP / greedy expert
    #: the trajopt expert's starts (planner names); []: its default (every other planner).
    #: Cheap starts make demonstrations affordable on teams where the receding horizon is
    #: slow (four mobile bases: 1.5 s a decision)
    expert_rivals: list[str] = field(default_factory=list)
    epochs: int = 30
    batch_size: int = 256
    learning_rate: float = 1e-3
    #: DAgger rounds after cloning: the policy drives the demo trajectories, every state it
    #: visits is labelled with the move toward the expert's positions, and it is refit
    dagger_rounds: int = 0
    #: what a DAgger round's labels head for: "plan", the expert's positions at the next pose;
    #: "refined", the next positions of the policy's own path after the trajectory optimiser
    #: (agents.trajopt.optimise_plan) has improved it, a plan through the states the policy
    #: met (where the expert's plan lies far from them, a move toward it is not what an
    #: expert would do there)
    dagger_labels: str = "plan"
    #: a folder for the expert's plans, shared between runs (training/runs/plan_cache.py);
    #: "": plan afresh every run
    plan_cache: str = ""
    #: a policy file to start from (its weights and observation statistics) instead of a
    #: fresh network: fine-tune a cloned or shipped policy under another RL setting (PPO's
    #: action std restarts at [policy] log_std_init; the statistics stay as loaded in RL)
    init_from: str = ""
    #: extra demonstrations by the same expert on random paths of the hard kind
    #: (:func:`cable_envs.trajectories.random_hard`, their own seed stream): random smooth
    #: paths, even the fastest, never lose closure, so without these a cloned policy never
    #: sees the moves the DP starts ahead of a closure loss; DAgger drives them too; 0: none
    hard_demos: int = 0
    #: extra demonstrations on paths of the held-out family's kinds (corners, spirals,
    #: long raster sweeps, fast; training.protocol.heldout), from their own seed stream:
    #: the random smooth paths never sweep the arena's edges at a constant pace, and the
    #: shipped policies lost to cascaded on exactly those sweeps; 0: none
    family_demos: int = 0
    #: a policy file whose actions this run's network learns instead of a planner's moves
    #: (distillation: training/runs/distil.py): the teacher drives the demonstration paths,
    #: then the student does in each DAgger round, every mode; "": clone ``expert``
    teacher: str = ""


def expert_planner(pretrain: PretrainConfig) -> Planner:
    """The planner a run's ``[pretrain]`` clones (its ``expert``, ``expert_rivals`` and
    ``dp_points``), built afresh: what the demonstrations and plan caches are made with,
    and what ``cable-envs compare expert`` rolls out. The DP as the lattice DP alone
    (``rivals=None``: the shipped demonstrations' expert, and fast)."""
    from agents import make_planner, make_planner_on_grid

    p = pretrain
    if p.expert == "dp":
        return make_planner("dp", points=p.dp_points, rivals=None)
    if p.expert_rivals:
        return make_planner(p.expert, rivals=tuple(p.expert_rivals), points=p.dp_points)
    return make_planner_on_grid(p.expert, p.dp_points)

@dataclass
class SoupConfig:
    #: RL fine-tunes of the warm-started policy, with seeds seed, seed + 1, ...; with
    #: runs > 1 the run's policy is the weight average of their final weights (a "model
    #: soup", Wortsman et al., 2022): fine-tunes from one start stay in one basin, and their
    #: average scores like the best of them, where one seed alone varies a lot
    runs: int = 1
    #: the warm-start (cloned) policy's share of that average (WiSE-FT, Wortsman et al.,
    #: 2022): the cloned policy is the more precise on slow paths, RL's on the hard ones
    clone_weight: float = 0.0
    #: env options the fine-tunes run with, over [env] (e.g. ``{hard_paths = 0.5}``: RL on
    #: the hard kind of path too, where closure is lost); the warm start and the
    #: evaluations keep [env]. What the policy reads and writes cannot change here.
    env: dict[str, Any] = field(default_factory=dict)


#: env options a soup's fine-tunes cannot change (``[soup] env``): what the policy reads and
#: writes, and the team
SOUP_FIXED_ENV = ("obs_include", "horizon", "action_mode", "ahead_steps", "describe",
                  "obs_mode", "neighbours")


@dataclass
class TeamsConfig:
    """Drawn teams (``random:<seed>``) for one policy that acts for any team (issue 27.3).
    Each is a seed range ``[start, stop)`` inside its use's range of
    :data:`training.protocol.seeds.TEAM_SEED_RANGES`; [] (the default): the [env] scenario."""
    #: the teams trained on; the run's ``n_envs`` copies of each step together
    train: list[int] = field(default_factory=list)
    #: the teams the best checkpoint is chosen on, each on every [eval] trajectory
    validation: list[int] = field(default_factory=list)
    #: the family drawn from (:data:`cable_envs.model.random_team.RANDOM_FAMILIES`):
    #: ``"random_arms"`` draws revolute arms too; a list trains (and validates) on each
    #: family's teams of the same seed ranges, family by family
    family: str | list[str] = "random"

    @property
    def families(self) -> list[str]:
        """:attr:`family` as a list."""
        return [self.family] if isinstance(self.family, str) else list(self.family)


@dataclass
class CheckpointConfig:
    every: int = 100_000  #: timesteps between checkpoints
    replay_buffer: bool = True  #: off-policy algorithms: keep the replay buffer for --resume


@dataclass
class TrainConfig:
    """A whole training run (see the module docstring for the file layout)."""
    name: str = "run"
    algo: str = "ppo"
    mode: str = "single"
    seed: int = 0
    total_timesteps: int = 1_000_000  #: of RL; with [soup] runs > 1, of each fine-tune
    n_envs: int = 16  #: parallel environments (copies of the team in the multi-agent modes)
    rounds: int = 10  #: independent mode: learners train in turn, this many rounds
    torch_threads: int = 1
    env: dict[str, Any] = field(default_factory=dict)
    algo_kwargs: dict[str, Any] = field(default_factory=dict)
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    normalize: NormalizeConfig = field(default_factory=NormalizeConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    pretrain: PretrainConfig = field(default_factory=PretrainConfig)
    soup: SoupConfig = field(default_factory=SoupConfig)
    teams: TeamsConfig = field(default_factory=TeamsConfig)
    checkpoint: CheckpointConfig = field(default_factory=CheckpointConfig)
    source: str = field(default="<dict>", repr=False)

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("source")
        return d

    def team_names(self, use: str) -> list[str]:
        """The drawn teams of ``use`` (``"train"`` or ``"validation"``) as scenario names."""
        r = getattr(self.teams, use)
        return [f"{f}:{s}" for f in self.teams.families for s in range(*r)] if r else []

    def for_team(self, scenario: str) -> TrainConfig:
        """This config on one team: ``[env] scenario`` set to it (what a team's
        demonstrations, plan cache and env are made from)."""
        from dataclasses import replace

        return replace(self, env={**self.env, "scenario": scenario})

    @property
    def env_config(self) -> EnvConfig:
        """``[env]`` resolved into the env's config (its problem, scenario and fingerprint
        with it), once: built again only if ``env`` was changed since."""
        key = repr(sorted(self.env.items()))
        cached = self.__dict__.get("_env_config")
        if cached is None or cached[0] != key:
            # describe is the multi-agent env's own option (what its local observation holds)
            cached = (key, EnvConfig.from_kwargs({k: v for k, v in self.env.items()
                                                  if k not in MULTI_AGENT_ENV_KEYS}))
            self.__dict__["_env_config"] = cached
        return cached[1]


TOP_KEYS = [f.name for f in fields(TrainConfig) if f.name != "source"]
_TABLES = {"policy": PolicyConfig, "normalize": NormalizeConfig, "eval": EvalConfig,
           "pretrain": PretrainConfig, "soup": SoupConfig, "teams": TeamsConfig,
           "checkpoint": CheckpointConfig}


def _check_type(where: str, key: str, value: Any, want: Any) -> None:
    ok = {int: lambda v: isinstance(v, int) and not isinstance(v, bool),
          float: lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
          str: lambda v: isinstance(v, str), bool: lambda v: isinstance(v, bool)}.get(want)
    if ok is not None and not ok(value):
        raise ConfigError(f"{where}: {key} must be {want.__name__}, got {value!r}")


def _build(cls, data: dict, where: str, prefix: str = ""):
    known = {f.name: f for f in fields(cls) if f.name != "source"}
    unknown = sorted(set(data) - set(known))
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {[prefix + k for k in unknown]}; "
                          f"known: {[prefix + k for k in known]}")
    kwargs = {}
    for k, v in data.items():
        f = known[k]
        if k in _TABLES and cls is TrainConfig:
            if not isinstance(v, dict):
                raise ConfigError(f"{where}: [{k}] must be a table")
            kwargs[k] = _build(_TABLES[k], v, where, f"{k}.")
            continue
        if k in ("env", "algo_kwargs"):
            if not isinstance(v, dict):
                raise ConfigError(f"{where}: [{k}] must be a table")
            kwargs[k] = dict(v)
            continue
        want = {"int": int, "float": float, "str": str, "bool": bool}.get(str(f.type))
        _check_type(where, prefix + k, v, want)
        kwargs[k] = float(v) if want is float else v
    return cls(**kwargs)


def _validate(cfg: TrainConfig, where: str) -> TrainConfig:
    def bad(key: str, msg: str) -> ConfigError:
        return ConfigError(f"{where}: {key} {msg}")

    if cfg.algo not in ALGORITHMS:
        raise bad("algo", f"must be one of {tuple(ALGORITHMS)}, got {cfg.algo!r}")
    if cfg.mode not in MODES:
        raise bad("mode", f"must be one of {MODES}, got {cfg.mode!r}")
    if cfg.mode != "single" and not ALGORITHMS[cfg.algo].multi_agent:
        multi = [a.name for a in ALGORITHMS.values() if a.multi_agent]
        raise bad("algo", f"the multi-agent modes train {multi} only, got {cfg.algo!r}")
    for key in ("total_timesteps", "n_envs", "rounds", "torch_threads"):
        if getattr(cfg, key) < 1:
            raise bad(key, f"must be >= 1, got {getattr(cfg, key)}")
    if cfg.eval.every < 1 or cfg.checkpoint.every < 1:
        raise bad("eval.every / checkpoint.every", "must be >= 1")
    if not cfg.policy.net_arch or not all(isinstance(n, int) and n > 0 for n in cfg.policy.net_arch):
        raise bad("policy.net_arch", f"must be a list of positive layer sizes, got {cfg.policy.net_arch}")
    arch = cfg.policy.actor_arch
    if not isinstance(arch, list) or not all(isinstance(n, int) and not isinstance(n, bool)
                                             and n > 0 for n in arch):
        raise bad("policy.actor_arch", f"must be a list of positive layer sizes (or [] for "
                  f"net_arch), got {arch!r}")
    if cfg.policy.activation not in ("tanh", "relu"):
        raise bad("policy.activation", f"must be 'tanh' or 'relu', got {cfg.policy.activation!r}")
    from agents import PLANNERS

    if cfg.pretrain.expert not in PLANNERS:
        raise bad("pretrain.expert", f"must be a planner {list(PLANNERS)}, got {cfg.pretrain.expert!r}")
    if cfg.pretrain.demos < 0 or cfg.pretrain.epochs < 1 or cfg.pretrain.batch_size < 1:
        raise bad("pretrain", "needs demos >= 0, epochs >= 1 and batch_size >= 1")
    rivals = cfg.pretrain.expert_rivals
    if rivals and cfg.pretrain.expert != "trajopt":
        raise bad("pretrain.expert_rivals", "are the trajopt expert's starts only, got "
                  f"{rivals} with expert {cfg.pretrain.expert!r}")
    if not isinstance(rivals, list) or any(r not in PLANNERS or r == "trajopt" for r in rivals):
        raise bad("pretrain.expert_rivals", f"must be a list of other planners "
                  f"{sorted(set(PLANNERS) - {'trajopt'})}, got {rivals!r}")
    if cfg.pretrain.dagger_rounds < 0:
        raise bad("pretrain.dagger_rounds", f"must be >= 0, got {cfg.pretrain.dagger_rounds}")
    sp = cfg.pretrain
    if sp.dagger_labels not in DAGGER_LABELS:
        raise bad("pretrain.dagger_labels", f"must be one of {list(DAGGER_LABELS)}, got "
                  f"{sp.dagger_labels!r}")
    if sp.dagger_labels != "plan" and (sp.teacher or not sp.dagger_rounds):
        raise bad("pretrain.dagger_labels", "applies to a planner expert's DAgger rounds: it "
                  "needs pretrain.dagger_rounds > 0 and no pretrain.teacher")
    if sp.dagger_rounds and (sp.demos == 0 or (cfg.mode != "single" and not sp.teacher)):
        raise bad("pretrain.dagger_rounds", "needs pretrain.demos > 0, and mode = 'single' "
                  "unless the expert is a pretrain.teacher")
    if sp.teacher:
        try:
            resolve_policy_file(sp.teacher)
        except (FileNotFoundError, TypeError) as exc:
            raise bad("pretrain.teacher", f"is not a policy file: {exc}") from None
        if sp.demos == 0 or sp.init_from or sp.expert_rivals:
            raise bad("pretrain.teacher", "needs pretrain.demos > 0 (the paths it drives), "
                      "and replaces the planner expert and init_from: set neither "
                      "expert_rivals nor init_from with it")
    if sp.init_from:
        try:
            resolve_policy_file(sp.init_from)
        except (FileNotFoundError, TypeError) as exc:
            raise bad("pretrain.init_from", f"is not a policy file: {exc}") from None

    for key in ("demos", "hard_demos", "family_demos"):
        if getattr(sp, key) > MAX_DEMOS:  # each seed stream holds MAX_DEMOS trajectories
            raise bad(f"pretrain.{key}", f"must be <= {MAX_DEMOS}, got {getattr(sp, key)}")
    if sp.hard_demos < 0 or (sp.hard_demos and sp.demos == 0):
        raise bad("pretrain.hard_demos", f"must be >= 0 and needs pretrain.demos > 0, got "
                  f"{sp.hard_demos} with demos {sp.demos}")
    if sp.family_demos < 0 or (sp.family_demos and sp.demos == 0):
        raise bad("pretrain.family_demos", f"must be >= 0 and needs pretrain.demos > 0, got "
                  f"{sp.family_demos} with demos {sp.demos}")
    so = cfg.soup
    if so.runs < 1 or not 0.0 <= so.clone_weight < 1.0:
        raise bad("soup", f"needs runs >= 1 and 0 <= clone_weight < 1, got runs {so.runs}, "
                  f"clone_weight {so.clone_weight}")
    if so.runs > 1 or so.clone_weight > 0:
        if not (sp.demos or sp.init_from) or cfg.mode == "independent":
            raise bad("soup", "averages fine-tunes of one warm start: it needs pretrain.demos "
                      "> 0 or pretrain.init_from, and mode 'single' or 'shared'")
    if so.env:
        if not isinstance(so.env, dict):
            raise bad("soup.env", f"must be a table of env options, got {so.env!r}")
        if not (so.runs > 1 or so.clone_weight > 0):
            raise bad("soup.env", "sets the fine-tunes' env: it needs a soup (runs > 1 or "
                      "clone_weight > 0)")
        fixed = sorted(set(so.env) & {"scenario", *SOUP_FIXED_ENV})
        if fixed:
            raise bad("soup.env", f"cannot change {fixed}: the fine-tunes' policy reads and "
                      "writes what the warm start's does")
        try:
            EnvConfig.from_kwargs({k: v for k, v in {**cfg.env, **so.env}.items()
                                   if k not in MULTI_AGENT_ENV_KEYS})
        except (TypeError, ValueError) as exc:
            raise bad("soup.env", f"is not a valid env: {exc}") from None
    if "trajectory" in cfg.env and cfg.env["trajectory"] is not None:
        raise bad("env.trajectory", "must be unset: policies train on random trajectories so "
                  "that the benchmark's named ones stay held out")
    _validate_teams(cfg, bad)
    try:
        cfg.env_config  # noqa: B018 (resolved once here, where a bad [env] is reported)
    except ValueError as exc:
        raise ConfigError(f"{where}: [env]: {exc}") from None

    check_algo_kwargs(cfg.algo, cfg.algo_kwargs, where)

    for spec in cfg.eval.trajectories:
        try:
            kind, _ = parse_eval_trajectory(spec)
        except ValueError as exc:
            raise ConfigError(f"{where}: eval.trajectories: {exc}") from None
        if kind in REPORT_ONLY:
            raise ConfigError(f"{where}: eval.trajectories: {spec!r} is in the final report's "
                              "held-out family; a run may choose its checkpoints on validation "
                              "sets only (validation:, validation_fast:, validation_hard:, "
                              "validation_slow:)")
    return cfg


def _validate_teams(cfg: TrainConfig, bad) -> None:
    describe = cfg.env.get("describe", False)
    if not isinstance(describe, bool):
        raise bad("env.describe", f"must be true or false, got {describe!r}")
    if describe and cfg.mode != "shared":
        raise bad("env.describe", f"is the decentralised env's (mode = 'shared'), got mode "
                  f"{cfg.mode!r}")
    t = cfg.teams
    from cable_envs.model.random_team import RANDOM_FAMILIES

    fams = t.family if isinstance(t.family, list) else [t.family]
    if not fams or len(set(map(str, fams))) < len(fams) or any(f not in RANDOM_FAMILIES for f in fams):
        raise bad("teams.family", f"must be one of {sorted(RANDOM_FAMILIES)} or a list of distinct "
                  f"ones, got {t.family!r}")
    for use in ("train", "validation"):
        r = getattr(t, use)
        lo, hi = TEAM_SEED_RANGES[use]
        if r != [] and not (isinstance(r, list) and len(r) == 2 and all(
                isinstance(v, int) and not isinstance(v, bool) for v in r)
                and lo <= r[0] < r[1] <= hi):
            raise bad(f"teams.{use}", f"must be a seed range [start, stop) inside its drawn "
                      f"teams' range [{lo}, {hi}), got {r!r}")
    if bool(t.train) != bool(t.validation):
        raise bad("teams", "needs both train and validation (or neither)")
    if t.train:
        if not describe:
            raise bad("teams", "trains one policy for many teams: it needs env.describe = true "
                      "(a fixed-size observation that describes the team)")
        if "scenario" in cfg.env:
            raise bad("env.scenario", "must be unset in a [teams] run: the teams are drawn")


def load_config(path_or_name: str | Path | dict, **overrides: Any) -> TrainConfig:
    """A :class:`TrainConfig` from a TOML path, a shipped config's name
    (``training/configs/<name>.toml``) or a dict; ``overrides`` replace top-level keys."""
    if isinstance(path_or_name, dict):
        data, where = dict(path_or_name), "<dict>"
    else:
        p = Path(path_or_name)
        if not p.suffix and not p.exists():
            p = CONFIG_DIR / f"{p}.toml"
        if not p.exists():
            shipped = sorted(q.stem for q in CONFIG_DIR.glob("*.toml"))
            raise ConfigError(f"training config {path_or_name} does not exist (shipped: {shipped})")
        where = str(p)
        try:
            data = tomllib.loads(p.read_text())
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise ConfigError(f"{where}: not valid TOML: {exc}") from None
    given = {k: v for k, v in overrides.items() if v is not None}
    _check_overrides(given)
    data.update(given)
    cfg = _build(TrainConfig, data, where)
    cfg.source = where
    return _validate(cfg, where)


def _check_overrides(overrides: dict[str, Any]) -> None:
    """Command-line overrides are checked as such (an error names the option, not the file)."""
    least = {"total_timesteps": 1, "seed": 0, "n_envs": 1, "rounds": 1, "torch_threads": 1}
    for k, v in overrides.items():
        flag = "--" + k.replace("_", "-")
        if k in least and (isinstance(v, bool) or not isinstance(v, int) or v < least[k]):
            raise ConfigError(f"command line: {flag} must be an integer >= {least[k]}, got {v!r}")


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):  # an inline table
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    if v is None:
        raise ValueError("TOML has no null: leave the key out")
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def dump_config(cfg: TrainConfig) -> str:
    """The resolved config as TOML text (what a saved run keeps)."""
    d = cfg.as_dict()
    lines = [f"{k} = {_toml_value(v)}" for k, v in d.items() if not isinstance(v, dict)]
    for k, v in d.items():
        if isinstance(v, dict):
            lines += ["", f"[{k}]"] + [f"{kk} = {_toml_value(vv)}" for kk, vv in v.items()
                                      if vv is not None]
    return "\n".join(lines) + "\n"
