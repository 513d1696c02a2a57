"""Bad input gets a typed error that names the field."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import EXAMPLE_F_E, EXAMPLE_Q, EXAMPLE_W_D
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
        ({"q": EXAMPLE_Q[:5]}, "q"),
        ({"q": np.zeros((6, 1))}, "q"),
        ({"f_e": [1.0, 2.0]}, "f_e"),
        ({"w_d": np.zeros(4)}, "w_d"),
        ({"q": "abc"}, "q"),
    ],
)
def test_wrong_shapes_name_the_field(kwargs, field) -> None:
    args = {"q": EXAMPLE_Q, "f_e": EXAMPLE_F_E, "w_d": EXAMPLE_W_D, **kwargs}
    with pytest.raises(InputError) as info:
        allocate(R, args["q"], args["f_e"], args["w_d"])
    assert info.value.field == field and field in str(info.value)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("field", ["q", "f_e", "w_d"])
def test_non_finite_input_is_rejected(field, bad) -> None:
    args = {"q": EXAMPLE_Q.copy(), "f_e": EXAMPLE_F_E.copy(), "w_d": EXAMPLE_W_D.copy()}
    args[field][1] = bad
    with pytest.raises(InputError, match="NaN or inf") as info:
        allocate(R, args["q"], args["f_e"], args["w_d"], method="paper")
    assert info.value.field == field


def test_non_finite_torque_in_audit() -> None:
    with pytest.raises(InputError, match="tau"):
        audit(R, EXAMPLE_Q, [0, 0, np.nan, 0, 0, 0], EXAMPLE_W_D)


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
        R.close_loop(EXAMPLE_Q, [2.0, 2.0, 0.0])
    _, hi = info.value.reach
    assert info.value.distance > hi and "out of reach" in str(info.value)
    assert isinstance(info.value, AllocationError) and isinstance(info.value, RuntimeError)


def test_newton_failure_is_a_convergence_error() -> None:
    with pytest.raises(ConvergenceError) as info:
        guess = EXAMPLE_Q + np.array([0, 0, 0, 0.5, 0.5, 0.5])
        R.close_loop(guess, R.task_pose(EXAMPLE_Q), max_iter=1)
    assert info.value.iterations == 1 and info.value.residual > 0


def test_singular_G_v_is_a_typed_error() -> None:
    q = np.array([0.3, -0.4, 0.5, np.pi / 2, 0.0, 0.2])  # clamp arm straight
    with pytest.raises(SingularConfigurationError) as info:
        R.kinematics(q)
    assert info.value.matrix == "G_v" and info.value.condition > info.value.limit
    assert isinstance(info.value, np.linalg.LinAlgError)


def test_unknown_method_and_options() -> None:
    with pytest.raises(InputError, match="method"):
        allocate(R, EXAMPLE_Q, EXAMPLE_F_E, EXAMPLE_W_D, method="magic")
    with pytest.raises(InputError, match="options"):
        allocate(R, EXAMPLE_Q, EXAMPLE_F_E, EXAMPLE_W_D, method="paper", tau_max=3.0)
    with pytest.raises(InputError, match="weight"):
        allocate(R, EXAMPLE_Q, EXAMPLE_F_E, EXAMPLE_W_D, method="exact", weight=np.eye(6))


@pytest.mark.parametrize(
    "weight", [np.eye(5), -np.eye(6), np.triu(np.ones((6, 6))), np.full((6, 6), np.nan)]
)
def test_bad_weight(weight) -> None:
    with pytest.raises(InputError) as info:
        allocate(R, EXAMPLE_Q, EXAMPLE_F_E, EXAMPLE_W_D, method="paper", weight=weight)
    assert info.value.field == "weight"


# -- what the library refuses rather than guesses --------------------------------


@pytest.mark.parametrize(
    ("kwargs", "field", "words"),
    [
        ({"tau_max": "20"}, "limits.tau_max", "string"),
        ({"tau_max": -5.0}, "limits.tau_max", "non-negative"),
        ({"tau_max": [20.0, -1.0]}, "limits.tau_max", "non-negative"),
        ({"tau_max": True}, "limits.tau_max", "booleans"),
        ({"tau_max": 2 + 1j}, "limits.tau_max", "complex"),
        ({"tau_max": None}, "limits.tau_max", "real numbers"),
        ({"tau_max": 20.0, "tau_min": "-20"}, "limits.tau_min", "string"),
        ({"tau_max": 20.0, "tau_min": 30.0}, "limits.tau_min", "above tau_max"),
        ({"tau_max": 20.0, "rate": -1.0}, "limits.rate", "non-negative"),
        ({"tau_max": np.inf}, "limits.tau_max", "NaN or inf"),
    ],
)
def test_limits_refuse_in_the_constructor(kwargs, field, words) -> None:
    from dualarm_alloc import Limits

    with pytest.raises(InputError, match=words) as info:
        Limits(**kwargs)
    assert info.value.field == field


@pytest.mark.parametrize(
    ("bad", "words"),
    [
        (np.array([True, False, True]), "booleans"),
        (np.array([10.0, 50.0, 0.0], dtype=complex), "complex"),
        (["10", "50", "0"], "strings"),
        ([10.0, None, 0.0], "real numbers"),
        ("10 50 0", "string"),
    ],
)
@pytest.mark.parametrize("method", ["exact", "qp"])
def test_non_real_wrenches_are_refused(bad, words, method) -> None:
    from dualarm_alloc import Limits

    options = {"limits": Limits(20.0)} if method == "qp" else {}
    with pytest.raises(InputError, match=words) as info:
        allocate(R, EXAMPLE_Q, bad, EXAMPLE_W_D, method=method, **options)
    assert info.value.field == "f_e"


@pytest.mark.parametrize(
    "call",
    [
        lambda: allocate(None, EXAMPLE_Q, EXAMPLE_F_E, EXAMPLE_W_D),
        lambda: allocate("paper", EXAMPLE_Q, EXAMPLE_F_E, EXAMPLE_W_D, method="qp"),
        lambda: audit(None, EXAMPLE_Q, np.zeros(6), EXAMPLE_W_D),
    ],
)
def test_a_robot_that_is_not_a_robot(call) -> None:
    with pytest.raises(InputError) as info:
        call()
    assert info.value.field == "robot"


def test_allocator_and_batch_refuse_a_missing_robot() -> None:
    from dualarm_alloc import Allocator
    from dualarm_alloc.batch import allocate_batch

    with pytest.raises(InputError, match="DualArm"):
        Allocator(None)
    with pytest.raises(InputError, match="DualArm"):
        allocate_batch(None, EXAMPLE_Q[None], EXAMPLE_F_E[None], EXAMPLE_W_D[None])


def test_tau_prev_without_a_rate_bound_is_an_error() -> None:
    from dualarm_alloc import Allocator, Limits

    for options in ({"limits": Limits(20.0)}, {}):
        with pytest.raises(InputError, match="rate") as info:
            allocate(R, EXAMPLE_Q, EXAMPLE_F_E, EXAMPLE_W_D, "qp", tau_prev=np.zeros(6), **options)
        assert info.value.field == "tau_prev"
    step = Allocator(R, limits=Limits(20.0))
    with pytest.raises(InputError, match="rate"):
        step(EXAMPLE_Q, EXAMPLE_F_E, EXAMPLE_W_D, tau_prev=np.zeros(6))


@pytest.mark.parametrize("field", ["f_e", "w_d", "q"])
@pytest.mark.parametrize("magnitude", [1e13, 1e200, 1e308])
def test_magnitudes_past_the_bound_are_refused(field, magnitude) -> None:
    from dualarm_alloc import Limits
    from dualarm_alloc._validate import MAX_MAGNITUDE

    assert magnitude > MAX_MAGNITUDE
    args = {"q": EXAMPLE_Q.copy(), "f_e": EXAMPLE_F_E.copy(), "w_d": EXAMPLE_W_D.copy()}
    args[field][0] = magnitude
    for method, options in (("exact", {}), ("qp", {"limits": Limits(20.0)})):
        with pytest.raises(InputError, match="exceeds") as info:
            allocate(R, args["q"], args["f_e"], args["w_d"], method=method, **options)
        assert info.value.field == field


@pytest.mark.parametrize("magnitude", [1e3, 1e6, 1e9, 1e12])
@pytest.mark.parametrize("field", ["f_e", "w_d"])
def test_huge_wrenches_within_the_bound_get_an_honest_status(field, magnitude) -> None:
    """Up to the bound the status is never 'optimal' when a level is not met.

    The levels are judged here independently of the allocator: the audit of the
    returned torque against f_e, and the platform wrench s against 0.
    """
    from dualarm_alloc import Limits, SolverError, Status

    f_e, w_d = EXAMPLE_F_E.copy(), EXAMPLE_W_D.copy()
    if field == "f_e":
        f_e *= magnitude / np.abs(f_e).max()
    else:
        w_d *= magnitude / np.abs(w_d).max()
    for backend in (None, "daqp"):
        try:
            res = allocate(R, EXAMPLE_Q, f_e, w_d, "qp", limits=Limits(20.0), backend=backend)
        except SolverError:
            continue  # a typed failure is honest; a wrong status is not
        assert np.all(np.abs(res.tau) <= 20.0 + 1e-9)
        a = audit(R, EXAMPLE_Q, res.tau, w_d)
        scale = 1.0 + np.abs(f_e).max() + np.abs(w_d).max()
        task_met = np.abs(a.w_e - f_e).max() <= 1e-9 * scale
        comp_met = np.abs(a.s).max() <= 1e-9 * scale
        if res.status is Status.OPTIMAL:
            assert task_met and comp_met
        if not task_met:
            assert res.status is Status.TASK_DEGRADED


def test_batch_names_the_bad_row_and_the_short_argument() -> None:
    from dualarm_alloc.batch import allocate_batch

    Q = np.tile(EXAMPLE_Q, (5, 1))
    F = np.tile(EXAMPLE_F_E, (5, 1))
    D = np.tile(EXAMPLE_W_D, (5, 1))
    bad = Q.copy()
    bad[3, 2] = np.nan
    with pytest.raises(InputError, match="NaN") as info:
        allocate_batch(R, bad, F, D)
    assert info.value.field == "q[3]"
    huge = D.copy()
    huge[2, 0] = 1e20
    with pytest.raises(InputError, match="exceeds") as info:
        allocate_batch(R, Q, F, huge, method="qp")
    assert info.value.field == "w_d[2]"
    with pytest.raises(InputError, match="rows") as info:
        allocate_batch(R, Q, F[:4], D)
    assert info.value.field == "f_e"
    with pytest.raises(InputError, match="rows") as info:
        allocate_batch(R, Q, F, D[:2])
    assert info.value.field == "w_d"
    with pytest.raises(InputError, match="booleans") as info:
        allocate_batch(R, Q, F.astype(bool), D)
    assert info.value.field == "f_e"


def test_the_box_solver_raises_only_typed_errors() -> None:
    from dualarm_alloc import SolverError
    from dualarm_alloc._fast.boxls import box3_ls

    singular = [[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    zero = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    lo, hi = [-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]
    with pytest.raises(SolverError, match="boxls") as info:
        box3_ls(singular, [0.0, 0.0, 5.0], lo, hi)  # a zero pivot in the free block
    assert info.value.backend == "boxls"
    with pytest.raises(SolverError, match="boxls"):
        box3_ls(zero, [5.0, 5.0, 5.0], lo, hi)
    # An active set that does not settle is an error too, not a wrong answer.
    spd = [[2.0, 0.5, 0.1], [0.5, 3.0, 0.2], [0.1, 0.2, 1.0]]
    with pytest.raises(SolverError, match="no answer in 0"):
        box3_ls(spd, [5.0, 0.0, 0.0], lo, hi, max_iter=0)


def test_backend_is_an_abstract_base() -> None:
    from dualarm_alloc import QP, Backend, QPSolution, QPStatus

    class NoSolve(Backend):
        name = "nosolve"

    with pytest.raises(TypeError, match="abstract"):
        NoSolve()

    class Zero(Backend):
        name = "zero"

        def solve(self, qp: QP) -> QPSolution:
            return QPSolution(np.zeros(qp.R.shape[1]), QPStatus.OPTIMAL)

    qp = QP(
        np.eye(2),
        np.zeros(2),
        np.full(2, -1.0),
        np.ones(2),
        np.zeros((0, 2)),
        np.zeros(0),
        np.zeros(0),
    )
    assert Zero().solve(qp).x.shape == (2,)


def test_every_error_pickles_with_its_message_and_fields() -> None:
    """A worker process or a Dask task sends an error back by pickle: it must arrive whole."""
    import pickle

    from dualarm_alloc import exceptions as E

    made = [
        E.InputError("f_e", "contains NaN"),
        E.GeometryError("links", "must be positive"),
        E.URDFError("no joint named 'x'"),
        E.UnreachablePoseError("too far", 1.5, (0.2, 1.0)),
        E.ConvergenceError("no convergence", 1e-3, 50),
        E.SingularConfigurationError("G_v", 1e9, 1e8, 17),
        E.ExtraNotInstalled("simulation", "mujoco", "sim"),
        E.InfeasibleError("contradict", diagnostic="tau[0] off by 3"),
        E.SolverError("stalled", backend="daqp"),
        E.BackendNotFound("no backend 'x'"),
    ]
    for exc in made:
        back = pickle.loads(pickle.dumps(exc))
        assert type(back) is type(exc) and str(back) == str(exc)
        assert vars(back) == vars(exc)
    assert pickle.loads(pickle.dumps(made[5])).row == 17


def test_close_loop_checks_its_tolerance_and_iterations() -> None:
    import numpy as np
    import pytest

    from dualarm_alloc import DualArm, InputError

    robot = DualArm.paper()
    q0 = np.array([-1.1, -1.3, 1.0, np.pi / 2 - 0.6, -1.2, -0.9])
    pose = robot.task_pose(q0)
    for kw, field in (({"tol": -1.0}, "tol"), ({"tol": float("nan")}, "tol"),
                      ({"max_iter": -1}, "max_iter"), ({"max_iter": 2.5}, "max_iter"),
                      ({"max_iter": True}, "max_iter")):  # fmt: skip
        with pytest.raises(InputError, match=field):
            robot.close_loop(q0, pose, **kw)


def test_contact_limits_name_their_mistakes() -> None:
    import pytest

    from dualarm_alloc import InputError, WrenchLimits

    with pytest.raises(InputError, match="half_size"):
        WrenchLimits.contact(0.5, [1, 0, 0], half_size=0.05, torsion=0.01)
    with pytest.raises(InputError, match="half_size"):
        WrenchLimits.contact(0.5, [1, 0, 0], half_size=(0.05, 0.05, 0.05), torsion=0.01)
    with pytest.raises(InputError, match="half_size"):
        WrenchLimits.contact(0.5, [1, 0, 0], half_size=(0.05, -0.05), torsion=0.01)
    with pytest.raises(InputError, match="preload"):
        WrenchLimits.contact(0.5, [1, 0, 0], half_size=(0.05, 0.05), torsion=0.01, preload=-1.0)
    with pytest.raises(InputError, match="preload"):
        WrenchLimits.friction(0.5, [1.0, 0.0], preload=-1.0)


def test_a_cold_kernel_cache_is_announced_once(tmp_path, capsys, monkeypatch) -> None:
    import importlib.util

    import pytest

    pytest.importorskip("numba")
    from dualarm_alloc._fast import jit as J

    src = tmp_path / "kern.py"
    src.write_text("def kernel(x):\n    return x + 1\n")
    spec = importlib.util.spec_from_file_location("kern", src)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    monkeypatch.setattr(J, "_announced", [False])
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    J._announce_if_cold(mod.kernel)
    J._announce_if_cold(mod.kernel)
    err = capsys.readouterr().err
    assert err.count("compiling its numba kernels") == 1 and "warmup" in err
    # A kernel whose compiled code is on disk (the suite has run it) says nothing.
    import numpy as np

    from dualarm_alloc._fast import closed_tree
    from dualarm_alloc.dynamics import inertial_load
    from dualarm_alloc.model import DualArm

    inertial_load(DualArm.paper(), np.zeros(6) + 0.3, np.zeros(6), np.zeros(6))
    monkeypatch.setattr(J, "_announced", [False])
    J._announce_if_cold(closed_tree.held_rates.py_func)
    assert capsys.readouterr().err == ""
