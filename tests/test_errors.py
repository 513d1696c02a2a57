"""Bad input gets a typed error that names the field."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import DESIGN_F_E, DESIGN_Q, DESIGN_W_D
from dualarm_alloc import (
    AllocationError,
    ConvergenceError,
    DualArm,
    GeometryError,
    InputError,
    SingularConfigurationError,
    UnreachablePoseError,
    VehicleBox,
    allocate,
    audit,
)

R = DualArm.paper()


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"q": DESIGN_Q[:5]}, "q"),
        ({"q": np.zeros((6, 1))}, "q"),
        ({"f_e": [1.0, 2.0]}, "f_e"),
        ({"w_d": np.zeros(4)}, "w_d"),
        ({"q": "abc"}, "q"),
    ],
)
def test_wrong_shapes_name_the_field(kwargs, field) -> None:
    args = {"q": DESIGN_Q, "f_e": DESIGN_F_E, "w_d": DESIGN_W_D, **kwargs}
    with pytest.raises(InputError) as info:
        allocate(R, args["q"], args["f_e"], args["w_d"])
    assert info.value.field == field and field in str(info.value)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("field", ["q", "f_e", "w_d"])
def test_non_finite_input_is_rejected(field, bad) -> None:
    args = {"q": DESIGN_Q.copy(), "f_e": DESIGN_F_E.copy(), "w_d": DESIGN_W_D.copy()}
    args[field][1] = bad
    with pytest.raises(InputError, match="NaN or inf") as info:
        allocate(R, args["q"], args["f_e"], args["w_d"], method="paper")
    assert info.value.field == field


def test_non_finite_torque_in_audit() -> None:
    with pytest.raises(InputError, match="tau"):
        audit(R, DESIGN_Q, [0, 0, np.nan, 0, 0, 0], DESIGN_W_D)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"platform": 0.0}, "platform"),
        ({"clamp_hand": -0.1}, "clamp_hand"),
        ({"task_hand": np.nan}, "task_hand"),
        ({"clamp_links": (0.3, -0.2)}, "clamp_links[1]"),
        ({"task_links": (0.0, 0.2)}, "task_links[0]"),
        ({"b_fraction": 1.5}, "b_fraction"),
        ({"dependent": (0, 1)}, "dependent"),
        ({"dependent": (0, 1, 9)}, "dependent"),
    ],
)
def test_bad_geometry_is_rejected(kwargs, field) -> None:
    with pytest.raises(InputError) as info:
        DualArm.paper(**kwargs)
    assert info.value.field == field


def test_bad_vehicle_and_scale() -> None:
    with pytest.raises(GeometryError, match=r"vehicle\.length"):
        VehicleBox(length=0.0)
    with pytest.raises(InputError, match="factor"):
        R.scaled(-1.0)


def test_unreachable_pose_is_reported_with_the_reach() -> None:
    with pytest.raises(UnreachablePoseError) as info:
        R.close_loop(DESIGN_Q, [2.0, 2.0, 0.0])
    _, hi = info.value.reach
    assert info.value.distance > hi and "out of reach" in str(info.value)
    assert isinstance(info.value, AllocationError) and isinstance(info.value, RuntimeError)


def test_newton_failure_is_a_convergence_error() -> None:
    with pytest.raises(ConvergenceError) as info:
        guess = DESIGN_Q + np.array([0, 0, 0, 0.5, 0.5, 0.5])
        R.close_loop(guess, R.task_pose(DESIGN_Q), max_iter=1)
    assert info.value.iterations == 1 and info.value.residual > 0


def test_singular_G_v_is_a_typed_error() -> None:
    q = np.array([0.3, -0.4, 0.5, np.pi / 2, 0.0, 0.2])  # clamp arm straight
    with pytest.raises(SingularConfigurationError) as info:
        R.kinematics(q)
    assert info.value.matrix == "G_v" and info.value.condition > info.value.limit
    assert isinstance(info.value, np.linalg.LinAlgError)


def test_unknown_method_and_options() -> None:
    with pytest.raises(InputError, match="method"):
        allocate(R, DESIGN_Q, DESIGN_F_E, DESIGN_W_D, method="magic")
    with pytest.raises(InputError, match="options"):
        allocate(R, DESIGN_Q, DESIGN_F_E, DESIGN_W_D, method="paper", tau_max=3.0)
    with pytest.raises(InputError, match="weight"):
        allocate(R, DESIGN_Q, DESIGN_F_E, DESIGN_W_D, method="exact", weight=np.eye(6))


@pytest.mark.parametrize(
    "weight", [np.eye(5), -np.eye(6), np.triu(np.ones((6, 6))), np.full((6, 6), np.nan)]
)
def test_bad_weight(weight) -> None:
    with pytest.raises(InputError) as info:
        allocate(R, DESIGN_Q, DESIGN_F_E, DESIGN_W_D, method="paper", weight=weight)
    assert info.value.field == "weight"
