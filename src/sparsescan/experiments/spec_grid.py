"""The experiment grid: :class:`ExperimentSpec`, its checks, its expansion into cells and trials,
its identity (fingerprint) and its building from a parsed table."""

from __future__ import annotations

import hashlib
from collections.abc import Iterator
from dataclasses import dataclass, field

from .._validate import check_positive_int
from ..budget import check_bits
from .spec_axes import Budget, ReconstructorSpec, SamplerSpec, _budgets_from, ratio_for
from .spec_fields import SpecError, _check_label, _check_spec_name, _plain, _require, _short
from .spec_hashing import canonical_json, config_hash
from ..limits import MAX_SPEC_SCENES
from .spec_limits import MAX_CELLS, MAX_EXPANDED_TRIALS, MAX_SEED, MAX_TRIALS

#: The trial function every spec runs unless it names another ("module:function").
DEFAULT_TRIAL = "sparsescan.experiments.trial:run_trial"
UNKNOWN_POLICIES = ("mask", "zero")
#: The version of the config layout; bump it when a key's meaning changes so old rows never match.
#: 2: the k-NN neighbourhood, the draw and two-stage's pilot share are named ``neighbourhood``,
#: ``draw`` and ``alpha`` (NAMES.md); version-1 rows were keyed ``shape``, ``representatives``,
#: ``pilot_fraction``.
CONFIG_VERSION = 2


@dataclass(frozen=True)
class Trial:
    """One unit of work: a pure function of (config, seed)."""

    config: dict
    seed: int
    key: str  # the config hash

    @property
    def label(self) -> str:
        c = self.config
        return f"{c['scene']} {c['sampler_label']} {c['budget_kind']}={c['budget_value']:g} {c['reconstructor_label']} seed={self.seed}"


@dataclass(frozen=True)
class Cell:
    """One (scene, unknown, sampler, budget, reconstructor) combination before the trials."""

    scene: str
    unknown: str
    sampler: SamplerSpec
    budget: Budget
    reconstructor: ReconstructorSpec
    ratio: float | None  # None: infeasible under the memory model


@dataclass(frozen=True)
class ExperimentSpec:
    """A declared experiment grid.

    Parameters
    ----------
    name: identifies the spec inside a store (a store may hold several specs, one per name).
    scenes: scene sources for ``sparsescan.data.load_scene`` ("middlebury/2006/Aloe", a file path).
    samplers, budgets, reconstructors: the grid's axes.
    trials: Monte-Carlo trials per cell; trial t runs with seed ``seed + t``.
    unknown: how pixels without ground truth are treated, one run per policy: "mask" (excluded
        from sampling returns and from the score) or "zero" (kept as depth 0, as a MATLAB pipeline
        reading the PNG would).
    crop: ``(row0, col0, height, width)`` applied to every scene, ``(height, width)`` for the
        centred window of that size (scenes of different sizes), or None.
    bits: depth resolution n of the memory model (8 for Middlebury).
    trial: the trial function, "module:function", importable on every worker.
    description, notes: free text carried into the report.
    baseline: the label of the sampler the report measures every gain against; default the first
        sampler named ``"grid"`` (the paper's reference pattern), None when the spec has none.
        What the report shows, not what the grid computes: it leaves the fingerprint as it is.
    """

    name: str
    scenes: tuple
    samplers: tuple
    budgets: tuple
    reconstructors: tuple
    trials: int = 1
    seed: int = 0
    unknown: tuple = ("mask",)
    crop: tuple | None = None
    bits: int = 8
    trial: str = DEFAULT_TRIAL
    description: str = ""
    notes: tuple = ()
    metadata: dict = field(default_factory=dict)
    baseline: str | None = None

    def __post_init__(self) -> None:
        _check_spec_name(self.name)
        if isinstance(self.scenes, str):
            raise SpecError(f"scenes must be a list of scene sources; got the string {_short(self.scenes)} "
                            f"(write scenes = [{_short(self.scenes)}] for one scene)")
        if not isinstance(self.scenes, (list, tuple)) or not self.scenes:
            raise SpecError(f"scenes must be a non-empty list of scene sources; got {_short(self.scenes)}")
        if len(self.scenes) > MAX_SPEC_SCENES:
            raise SpecError(f"scenes lists {len(self.scenes)} scenes; a spec takes at most {MAX_SPEC_SCENES} "
                            "(sparsescan.limits): split the spec")
        for scene in self.scenes:
            _check_label(scene, name="scene")
        object.__setattr__(self, "scenes", tuple(self.scenes))
        for axis, kind in (("samplers", SamplerSpec), ("budgets", Budget), ("reconstructors", ReconstructorSpec)):
            items = getattr(self, axis)
            if not isinstance(items, (list, tuple)) or not items:
                raise SpecError(f"{axis} must be a non-empty list")
            for item in items:
                if not isinstance(item, kind):
                    raise SpecError(f"{axis} must hold {kind.__name__} items; got {type(item).__name__}")
            object.__setattr__(self, axis, tuple(items))
        labels = [s.label for s in self.samplers]
        if len(set(labels)) != len(labels):
            raise SpecError(f"sampler labels must be unique; got {labels}")
        labels = [r.label for r in self.reconstructors]
        if len(set(labels)) != len(labels):
            raise SpecError(f"reconstructor labels must be unique; got {labels}")
        try:
            check_positive_int(self.trials, name="trials")
            check_positive_int(self.seed, name="seed", minimum=0)
            check_bits(self.bits)
        except (TypeError, ValueError) as exc:
            raise SpecError(str(exc)) from None
        if self.trials > MAX_TRIALS:
            raise SpecError(f"trials must be at most {MAX_TRIALS} per cell; got {self.trials}")
        if self.seed + self.trials - 1 > MAX_SEED:
            raise SpecError(f"seed must leave room for its trials within the store's 64-bit integers: "
                            f"seed + trials - 1 <= 2**63 - 1 = {MAX_SEED}; got seed = {self.seed}, trials = {self.trials}")
        if isinstance(self.unknown, str):
            unknown = (self.unknown,)
        else:
            unknown = tuple(_require(self.unknown, (list, tuple), name="unknown"))
        if not unknown:
            raise SpecError(f"unknown must name at least one of {UNKNOWN_POLICIES}")
        for policy in unknown:
            if not isinstance(policy, str) or policy not in UNKNOWN_POLICIES:
                raise SpecError(f"unknown must be one of {UNKNOWN_POLICIES}; got {_short(policy)}")
        if len(set(unknown)) != len(unknown):
            raise SpecError(f"unknown must not repeat a policy; got {list(unknown)}")
        object.__setattr__(self, "unknown", unknown)
        if self.crop is not None:
            crop = tuple(_require(self.crop, (list, tuple), name="crop"))
            if len(crop) not in (2, 4) or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in crop) \
                    or crop[-1] < 1 or crop[-2] < 1:
                raise SpecError("crop must be (row0, col0, height, width) or (height, width) for a centred window, "
                                f"integers >= 0 with height, width >= 1; got {_short(self.crop)}")
            object.__setattr__(self, "crop", crop)
        if not isinstance(self.trial, str) or ":" not in self.trial:
            raise SpecError(f"trial must name a function as 'module:function'; got {_short(self.trial)}")
        _require(self.description, str, name="description")
        notes = (self.notes,) if isinstance(self.notes, str) else _require(self.notes, (list, tuple), name="notes")
        for note in notes:
            _require(note, str, name="notes[]")
        object.__setattr__(self, "notes", tuple(notes))
        _require(self.metadata, dict, name="metadata")
        object.__setattr__(self, "metadata", _plain(dict(self.metadata), where="metadata"))
        object.__setattr__(self, "baseline", self._baseline_label())
        self._check_size()
        if self.trial == DEFAULT_TRIAL:
            self._check_names()
        for sampler in self.samplers:  # a budget the memory model cannot read fails here, not mid-run
            for budget in sampler.budgets or self.budgets:
                ratio_for(budget, sampler, bits=self.bits)

    def _baseline_label(self) -> str | None:
        labels = [s.label for s in self.samplers]
        if self.baseline is None:
            return next((s.label for s in self.samplers if s.name == "grid"), None)
        if not isinstance(self.baseline, str) or self.baseline not in labels:
            raise SpecError(f"baseline must be the label of one of the spec's samplers ({', '.join(labels)}); "
                            f"got {_short(self.baseline)}")
        return self.baseline

    def _check_size(self) -> None:
        """Refuse a grid beyond the limits by arithmetic, before a single cell is built."""
        per_sampler = len(self.scenes) * len(self.unknown) * len(self.reconstructors)
        cells = sum(len(s.budgets or self.budgets) for s in self.samplers) * per_sampler
        if cells > MAX_CELLS:
            raise SpecError(f"the grid has {cells} cells (scenes x unknown x samplers' budgets x reconstructors); "
                            f"at most {MAX_CELLS} are accepted: split the spec")
        # Feasibility only removes cells, so this bounds the expansion from above; checking the
        # exact count would cost the memory-model arithmetic of every cell, which the cap allows.
        trials = sum(len(s.budgets or self.budgets) * (1 if s.deterministic else self.trials)
                     for s in self.samplers) * per_sampler
        if trials > MAX_EXPANDED_TRIALS:
            raise SpecError(f"trials = {self.trials} expands the grid of {cells} cells to {trials} trials; at most "
                            f"{MAX_EXPANDED_TRIALS} are accepted: lower trials or split the spec")

    def _check_names(self) -> None:
        """Catch a misspelt sampler or reconstructor before any trial runs (and fails)."""
        from ..reconstruct.registry import RECONSTRUCTORS
        from ..sampling.registry import SAMPLERS

        for sampler in self.samplers:
            entry = SAMPLERS.get(sampler.name)
            if entry is None:
                raise SpecError(f"sampler {sampler.label!r}: name must be one of {', '.join(SAMPLERS)}; "
                                f"got {sampler.name!r}")
            unknown = sorted(set(sampler.params) - entry.option_names)
            if unknown:
                raise SpecError(f"sampler {sampler.label!r}: {sampler.name!r} does not take {', '.join(unknown)}; "
                                f"it takes {', '.join(entry.options.field_names())}")
        methods = tuple(RECONSTRUCTORS) + ("none",)
        for reconstructor in self.reconstructors:
            if reconstructor.method not in methods:
                raise SpecError(f"reconstructor {reconstructor.label!r}: method must be one of "
                                f"{', '.join(methods)}; got {reconstructor.method!r}")
            method_entry = RECONSTRUCTORS.get(reconstructor.method)
            if method_entry is None:  # "none": no reconstruction, hence no options to check
                continue
            unknown = sorted(set(reconstructor.options) - method_entry.option_names)
            if unknown:
                takes = ", ".join(method_entry.options.field_names()) or "no options"
                raise SpecError(f"reconstructor {reconstructor.label!r}: {reconstructor.method!r} does not take "
                                f"{', '.join(unknown)}; it takes {takes}")

    # ---------------------------------------------------------------- expansion

    def cells(self) -> list[Cell]:
        """Every (scene, unknown, sampler, budget, reconstructor), feasible or not, in a fixed order."""
        return list(self.iter_cells())

    def iter_cells(self) -> Iterator[Cell]:
        """The cells of :meth:`cells`, one at a time."""
        ratios = {}
        for scene in self.scenes:
            for unknown in self.unknown:
                for sampler in self.samplers:
                    for budget in sampler.budgets or self.budgets:
                        key = (sampler.label, budget)
                        if key not in ratios:
                            ratios[key] = ratio_for(budget, sampler, bits=self.bits)
                        for reconstructor in self.reconstructors:
                            yield Cell(scene, unknown, sampler, budget, reconstructor, ratios[key])

    def config_for(self, cell: Cell) -> dict:
        """The trial config of a feasible cell: every input of the result, and nothing else.

        Parameters
        ----------
        cell
            One of :meth:`cells` whose ratio is not None.

        Returns
        -------
        dict
            JSON values only; its :func:`config_hash` identifies the trial in a store.
        """
        if cell.ratio is None:
            raise SpecError(f"cell {cell.scene} {cell.sampler.label} {cell.budget.kind}={cell.budget.value} is infeasible")
        return {
            "config_version": CONFIG_VERSION,
            "trial": self.trial,
            "scene": cell.scene,
            "crop": list(self.crop) if self.crop is not None else None,
            "unknown": cell.unknown,
            "sampler": cell.sampler.name,
            "sampler_label": cell.sampler.label,
            "sampler_params": cell.sampler.params,
            "memory_model": cell.sampler.memory_model,
            "budget_kind": cell.budget.kind,
            "budget_value": cell.budget.value,
            "ratio": cell.ratio,
            "bits": self.bits,
            "reconstructor": cell.reconstructor.method,
            "reconstructor_label": cell.reconstructor.label,
            "reconstructor_options": cell.reconstructor.options,
        }

    def iter_trials(self) -> Iterator[Trial]:
        """The trials of :meth:`expand`, one at a time (a grid at the limits is never held whole)."""
        for cell in self.iter_cells():
            if cell.ratio is None:
                continue
            config = self.config_for(cell)
            key = config_hash(config)
            count = 1 if cell.sampler.deterministic else self.trials
            for t in range(count):
                yield Trial(config, self.seed + t, key)

    def expand(self) -> list[Trial]:
        """All trials of the feasible cells, ordered cell by cell, seed by seed (at most
        :data:`MAX_EXPANDED_TRIALS`, checked when the spec is built)."""
        return list(self.iter_trials())

    # ---------------------------------------------------------------- identity

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "description": self.description,
            "scenes": list(self.scenes),
            "samplers": [s.to_dict() for s in self.samplers],
            "budgets": [b.to_dict() for b in self.budgets],
            "reconstructors": [r.to_dict() for r in self.reconstructors],
            "trials": self.trials,
            "seed": self.seed,
            "unknown": list(self.unknown),
            "crop": list(self.crop) if self.crop is not None else None,
            "bits": self.bits,
            "trial": self.trial,
            "notes": list(self.notes),
            "metadata": self.metadata,
            "baseline": self.baseline,
        }

    @property
    def fingerprint(self) -> str:
        """sha256 of what the spec computes (its grid), not of its prose: editing the description or
        notes keeps the fingerprint, changing any axis or the trial count changes it."""
        payload = self.to_dict()
        for prose in ("description", "notes", "metadata", "baseline"):
            payload.pop(prose)
        payload["config_version"] = CONFIG_VERSION
        return hashlib.sha256(canonical_json(payload).encode("ascii")).hexdigest()

    @classmethod
    def from_dict(cls, data: dict, *, source: str = "spec") -> "ExperimentSpec":
        """Build a spec from the layout of :meth:`to_dict` or of a TOML file (the "Experiments"
        page of the documentation).

        Parameters
        ----------
        data
            The parsed table.
        source
            What to call it in error messages (a file name).

        Returns
        -------
        ExperimentSpec
            The checked spec.

        Raises
        ------
        SpecError
            A wrong, missing or unknown field; the message names ``source`` and the field.
        """
        if not isinstance(data, dict):
            raise SpecError(f"{source}: a spec must be a table; got {type(data).__name__}")
        try:
            return cls._from_dict(data, source=source)
        except SpecError as exc:
            text = str(exc)
            raise SpecError(text if text.startswith(f"{source}:") else f"{source}: {text}") from None
        except RecursionError:
            raise SpecError(f"{source}: values are nested too deeply") from None

    @classmethod
    def _from_dict(cls, data: dict, *, source: str) -> "ExperimentSpec":
        allowed = {"name", "description", "scenes", "samplers", "budgets", "reconstructors", "trials", "seed",
                   "unknown", "crop", "bits", "trial", "notes", "metadata", "baseline"}
        extra = sorted(set(data) - allowed, key=repr)
        if extra:
            raise SpecError(f"{source}: unknown field(s) {extra}; allowed: {sorted(allowed)}")
        for required in ("name", "scenes", "samplers", "budgets", "reconstructors"):
            if required not in data:
                raise SpecError(f"{source}: missing required field {required!r}")

        def table_list(key):
            value = data[key]
            if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
                raise SpecError(f"{source}: {key} must be a list of tables ([[{key}]] in TOML); got {_short(value)}")
            return value

        def build(kind, key, fields):
            items = []
            for entry in table_list(key):
                unknown_keys = sorted(set(entry) - set(fields), key=repr)
                if unknown_keys:
                    raise SpecError(f"{source}: {key} entry has unknown field(s) {unknown_keys}; allowed: {list(fields)}")
                if fields[0] not in entry:
                    raise SpecError(f"{source}: {key} entry {_short(entry)} is missing its {fields[0]!r}")
                try:
                    items.append(kind(**entry))
                except TypeError as exc:
                    raise SpecError(f"{source}: {key} entry {_short(entry)}: {exc}") from None
            return items

        samplers = build(SamplerSpec, "samplers", ("name", "label", "params", "memory_model", "budgets"))
        reconstructors = build(ReconstructorSpec, "reconstructors", ("method", "label", "options"))
        budgets = _budgets_from(data["budgets"], where=f"{source}: budgets")
        kwargs = {k: data[k] for k in ("trials", "seed", "bits", "trial", "description", "metadata", "baseline")
                  if k in data}
        if "unknown" in data:
            kwargs["unknown"] = data["unknown"]
        if "crop" in data:
            kwargs["crop"] = data["crop"]
        if "notes" in data:
            kwargs["notes"] = data["notes"]
        return cls(name=data["name"], scenes=data["scenes"], samplers=tuple(samplers), budgets=tuple(budgets),
                   reconstructors=tuple(reconstructors), **kwargs)
