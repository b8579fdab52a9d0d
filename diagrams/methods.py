"""The balance methods compared in the paper's Sec. VI-B, each one typed value.

A method chooses the balance block (the CP-MPC of eq. (4)-(6), the instantaneous CP feedback
of [15] or the ZMP-tracking MPC of [20, 21]) and the stepping controller's settings (on or
off, the source of its nominal step, the weights w_F : w_tau : w_b of eq. (7)) and whether the
DSP scaler of eq. (8) runs. Every other parameter is shared by all methods; the parameters of
the blocks that only one method uses (method 3's CP-feedback gain K, ``CpFeedbackParams``;
method 4's dF weight w_f, ``ZmpMpcParams``) default to the values one rule chose for every
method alike (``scripts/tune_methods.py``, docs/decisions.md "One tuning rule"), and each method
is checked by the walk criterion (``sweeps/walk_criterion.py``).

A scenario's ``method`` field is the union :data:`Method` of the dataclasses below; in YAML it
is written with the class name as tag, e.g. ``method: !NoStepping {}`` (a field may be
changed inside the braces: ``method: !Proposed {stepping_weights: [500, 1, 500]}``). The
plain form ``method: no_stepping`` is read as the same value. ``--method NAME`` of the
examples and the sweeps' method names use :data:`METHODS` (name -> class), so all of them read
the same definition. The diagram builders (``diagrams/balance_loop.py``) read nothing else.
"""

import typing
from dataclasses import dataclass, field
from typing import ClassVar

from systems.step_adjustment import KHADIV_WEIGHTS, NOMINAL_SOURCES, PAPER_WEIGHTS, check_weights
from systems.validation import require_choice

BALANCE_BLOCKS = ("cp_mpc", "cp_feedback", "zmp_mpc")  # see diagrams/balance_loop.py


@dataclass
class _MethodFields:
    """The settings every method has (each subclass gives its own defaults)."""

    name: ClassVar[str] = ""  # the --method NAME
    balance: ClassVar[str] = "cp_mpc"  # balance block, one of BALANCE_BLOCKS
    footstep_adjustment: bool = True  # [-] footstep displacements dF in the balance MPC
    stepping: bool = True  # [-] eq. (7) on; False: fixed footsteps at the nominal timing
    # "mpc": F_ref,1 + dF_1, xi_T - F_nom; "pattern": [24], F_ref,1 and the walking pattern's
    # CP offset; "plan": [24] with its closed-form offset of a gait without DSP
    stepping_nominal: str = "mpc"
    # [-] w_F, w_tau, w_b of eq. (7) (the same w_F and w_b on x and y)
    stepping_weights: list[float] = field(default_factory=lambda: list(PAPER_WEIGHTS))
    dsp_scaler: bool = False  # [-] the DSP scaler of eq. (8)

    def validate(self, prefix: str = "method") -> None:
        require_choice(f"{prefix}.stepping_nominal", self.stepping_nominal, NOMINAL_SOURCES)
        check_weights(f"{prefix}.stepping_weights", self.stepping_weights)


@dataclass
class Proposed(_MethodFields):
    """The paper's method (Sec. V): CP-MPC with dF + stepping 500:1:1000 fed dF_1 and xi_T,
    without the DSP scaler (Fig. 3(b))."""

    name: ClassVar[str] = "proposed"


@dataclass
class ProposedDsp(_MethodFields):
    """The paper's method with the DSP scaler of eq. (8) (Fig. 4(b))."""

    name: ClassVar[str] = "proposed_dsp"
    dsp_scaler: bool = True  # [-]


@dataclass
class CpMpcKhadiv(_MethodFields):
    """Method 2: the previous CP-MPC [11] (no dF) + the stepping controller of [24]
    (1:5:1000, nominal step from the plan)."""

    name: ClassVar[str] = "cpmpc_khadiv"
    footstep_adjustment: bool = False  # [-]
    stepping_nominal: str = "pattern"  # [-]
    stepping_weights: list[float] = field(default_factory=lambda: list(KHADIV_WEIGHTS))  # [-]


@dataclass
class CpFeedbackKhadiv(_MethodFields):
    """Method 3: instantaneous CP feedback [15] + the stepping controller of [24]."""

    name: ClassVar[str] = "cp_feedback_khadiv"
    balance: ClassVar[str] = "cp_feedback"
    footstep_adjustment: bool = False  # [-] (the CP feedback has no dF)
    stepping_nominal: str = "pattern"  # [-]
    stepping_weights: list[float] = field(default_factory=lambda: list(KHADIV_WEIGHTS))  # [-]


@dataclass
class ZmpMpcStepping(_MethodFields):
    """Method 4: CoM-jerk ZMP-tracking MPC with footstep variables [20, 21] + our stepping
    controller fed its dF_1 and end-of-SSP CP (500:1:1000)."""

    name: ClassVar[str] = "zmp_mpc_stepping"
    balance: ClassVar[str] = "zmp_mpc"


@dataclass
class NoStepping(_MethodFields):
    """The floor: fixed footsteps at the nominal timing, the CP-MPC's ZMP only (no dF)."""

    name: ClassVar[str] = "no_stepping"
    footstep_adjustment: bool = False  # [-]
    stepping: bool = False  # [-]


# The scenario field's type: one of the methods (the first is the default without a tag).
Method = typing.Union[  # noqa: UP007 (yaml_load_typed reads typing.Union)
    Proposed, ProposedDsp, CpMpcKhadiv, CpFeedbackKhadiv, ZmpMpcStepping, NoStepping
]
METHODS: dict[str, type] = {cls.name: cls for cls in typing.get_args(Method)}
for _cls in METHODS.values():
    assert _cls.balance in BALANCE_BLOCKS, _cls


def method_named(name: str):
    """A default instance of the method called ``name`` (a key of METHODS)."""
    if name not in METHODS:
        raise ValueError(f"method = {name!r}: must be one of {', '.join(METHODS)}")
    return METHODS[name]()


def method_tags() -> dict[str, str]:
    """method name -> its YAML tag (the class name)."""
    return {name: cls.__name__ for name, cls in METHODS.items()}


def apply_method(scenario, name: str):
    """A deep copy of ``scenario`` (a LipmScenario or a WalkingScenario) running the method
    called ``name`` with its default settings; every other field is kept."""
    import copy

    method = method_named(name)
    out = copy.deepcopy(scenario)
    out.method = method
    return out


# the methods of each of the paper's disturbance-polygon figures (Fig. 3(b): the four
# methods of Sec. VI-B and the no-stepping floor; Fig. 4(b): with and without the DSP scaler)
FIGURE_METHODS = {
    "3b": ("proposed", "cpmpc_khadiv", "cp_feedback_khadiv", "zmp_mpc_stepping", "no_stepping"),
    "4b": ("proposed", "proposed_dsp"),
}
for _names in FIGURE_METHODS.values():
    assert set(_names) <= set(METHODS), _names
