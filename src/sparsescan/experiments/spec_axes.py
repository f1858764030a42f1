"""The axes of an experiment grid: a sampler with its parameters, a reconstructor with its options,
and a budget (``xi`` or ``chi``) with its conversion to a sampling ratio through the memory model."""

from __future__ import annotations

from dataclasses import dataclass, field

from .._validate import check_fraction
from ..budget import MEMORY_MODELS  # storage families (eq. 15, 20, 31); a sampler's is its registry entry's
from ..deprecation import rename_deprecated
from .spec_fields import SpecError, _check_label, _plain, _require, _short

BUDGET_KINDS = ("xi", "chi")


def _registered(name: str):
    """The sampler registry's entry of ``name``, or None for a name it does not hold."""
    from ..sampling.registry import SAMPLERS

    return SAMPLERS.get(name)


@dataclass(frozen=True)
class SamplerSpec:
    """One sampler with its parameters, as it appears in a table row.

    ``name`` is a ``sparsescan.sample`` sampler; ``params`` its keyword options (not the ratio,
    which comes from the budget); ``label`` the row name in reports ("4-NN square", "[13]");
    ``memory_model`` the storage family used to turn a ``chi`` budget into ``xi``; ``budgets``,
    when given, replaces the spec's budgets for this sampler alone (Fig. 8's grid runs only at the
    pilot ratio).
    """

    name: str
    label: str = ""
    params: dict = field(default_factory=dict)
    memory_model: str = ""
    budgets: tuple | None = None

    def __post_init__(self) -> None:
        _check_label(self.name, name="sampler name")
        if self.label != "":
            _check_label(self.label, name=f"sampler {self.name!r} label")
        object.__setattr__(self, "label", self.label or self.name)
        _require(self.params, dict, name=f"sampler {self.label!r} params")
        _require(self.memory_model, str, name=f"sampler {self.label!r} memory_model")
        entry = _registered(self.name)
        params = dict(self.params)
        if entry is not None:
            try:
                params = rename_deprecated(params, entry.option_names)
            except TypeError as exc:
                raise SpecError(f"sampler {self.label!r}: {exc}") from None
        object.__setattr__(self, "params", _plain(params, where=f"sampler {self.label!r} params"))
        # A sampler the registry does not know (a custom trial's) stores an irregular pattern.
        model = self.memory_model or (entry.memory_model if entry is not None else "irregular")
        if model not in MEMORY_MODELS:
            raise SpecError(f"sampler {self.label!r} memory_model must be one of {MEMORY_MODELS}; got {model!r}")
        object.__setattr__(self, "memory_model", model)
        if "ratio" in self.params:
            raise SpecError(f"sampler {self.label!r}: give the ratio as a budget, not as a parameter")
        if self.budgets is not None:
            _require(self.budgets, (list, tuple), name=f"sampler {self.label!r} budgets")
            budgets = tuple(_budget_from(b, where=f"sampler {self.label!r} budgets") for b in self.budgets)
            if not budgets:
                raise SpecError(f"sampler {self.label!r} budgets must be non-empty when given")
            object.__setattr__(self, "budgets", budgets)

    @property
    def deterministic(self) -> bool:
        """A sampler that draws nothing at random gives the same pattern for every seed, so one
        trial per cell is enough."""
        entry = _registered(self.name)
        return entry is not None and not entry.randomised

    def to_dict(self) -> dict:
        out = {"name": self.name, "label": self.label, "params": self.params, "memory_model": self.memory_model}
        if self.budgets is not None:
            out["budgets"] = [b.to_dict() for b in self.budgets]
        return out


@dataclass(frozen=True)
class ReconstructorSpec:
    """A ``sparsescan.reconstruct`` method with its options; ``method="none"`` skips reconstruction
    (sampling-only experiments such as Table I and V)."""

    method: str
    label: str = ""
    options: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        _check_label(self.method, name="reconstructor method")
        if self.label != "":
            _check_label(self.label, name=f"reconstructor {self.method!r} label")
        object.__setattr__(self, "label", self.label or self.method)
        _require(self.options, dict, name=f"reconstructor {self.label!r} options")
        object.__setattr__(self, "options", _plain(dict(self.options), where=f"reconstructor {self.label!r} options"))
        if self.method == "none" and self.options:
            raise SpecError("reconstructor 'none' takes no options")

    def to_dict(self) -> dict:
        return {"method": self.method, "label": self.label, "options": self.options}


@dataclass(frozen=True)
class Budget:
    """A sampling ratio (``kind="xi"``) or a target compression ratio (``kind="chi"``), in (0, 1)."""

    kind: str
    value: float

    def __post_init__(self) -> None:
        if not isinstance(self.kind, str) or self.kind not in BUDGET_KINDS:
            raise SpecError(f"budget kind must be one of {BUDGET_KINDS}; got {_short(self.kind)}")
        try:
            value = check_fraction(self.value, name=f"budget {self.kind}")
        except (TypeError, ValueError) as exc:
            raise SpecError(str(exc)) from None
        object.__setattr__(self, "value", value)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "value": self.value}


def _budget_from(value, *, where: str) -> Budget:
    if isinstance(value, Budget):
        return value
    if isinstance(value, dict) and set(value) == {"kind", "value"}:
        return Budget(value["kind"], value["value"])
    if isinstance(value, dict) and len(value) == 1:
        (kind, number), = value.items()
        return Budget(kind, number)
    raise SpecError(f"{where}: a budget is {{kind = 'xi'|'chi', value = ...}} or {{xi = ...}}; got {_short(value)}")


def ratio_for(budget: Budget, sampler: SamplerSpec, *, bits: int, alpha: float | None = None) -> float | None:
    """The sampling ratio xi a budget gives ``sampler``.

    Parameters
    ----------
    budget
        An xi budget (used as it is) or a chi budget (turned into xi by the memory model).
    sampler
        The sampler (its ``memory_model``).
    bits
        Bits per sample n.
    alpha
        The k-NN pilot share (default: the sampler's ``alpha`` parameter, else 0.5).

    Returns
    -------
    float or None
        xi, or None where the memory model cannot fit the chi budget.

    Raises
    ------
    SpecError
        The memory model refuses ``bits`` or ``alpha``.
    """
    if budget.kind == "xi":
        return budget.value
    from ..budget import max_ratio

    if alpha is None:
        alpha = sampler.params.get("alpha", 0.5)
    try:
        return max_ratio(sampler.memory_model, budget.value, bits=bits, alpha=alpha)
    except (TypeError, ValueError) as exc:
        raise SpecError(f"sampler {sampler.label!r}: {exc}") from None


def _budgets_from(value, *, where: str) -> list[Budget]:
    """``{xi = [0.1, 0.2]}`` / ``{chi = [...]}`` or a list of ``{kind, value}`` tables."""
    if isinstance(value, dict):
        budgets: list[Budget] = []
        for kind, values in value.items():
            if kind not in BUDGET_KINDS:
                raise SpecError(f"{where} keys must be among {BUDGET_KINDS}; got {_short(kind)}")
            budgets.extend(Budget(kind, v) for v in (values if isinstance(values, list) else [values]))
        if not budgets:
            raise SpecError(f"{where} must hold at least one budget")
        return budgets
    if isinstance(value, list):
        return [_budget_from(v, where=where) for v in value]
    raise SpecError(f"{where} must be a table such as {{xi = [0.1, 0.2]}} or a list of budgets; got {_short(value)}")
