"""Every documented error, provoked: wrong shapes, NaN and infinity for every method and argument;
each kind of bad URDF; a singular mass matrix; options out of range."""

from __future__ import annotations

import numpy as np
import pytest

import adaptarm
from urdf_text import Joint, Link, chain, urdf

# method -> its array arguments, in order
METHODS = {
    "rnea": ["q", "qd", "qdd"],
    "mass_matrix": ["q"],
    "coriolis_matrix": ["q", "qd"],
    "gravity": ["q"],
    "forward_dynamics": ["q", "qd", "tau"],
    "kinetic_energy": ["q", "qd"],
    "potential_energy": ["q"],
    "regressor": ["q", "qd", "qd_r", "qdd_r"],
    "momentum_regressor": ["q", "qd"],
    "gravity_coriolis_transpose_regressor": ["q", "qd"],
}

CASES = [(m, a) for m, args in METHODS.items() for a in args]

# methods that also take (N, dof) arrays of N rows (tests/test_batch_identify.py)
BATCHED = {"rnea", "mass_matrix", "forward_dynamics", "regressor"}


@pytest.fixture(scope="module", params=["demo", "kco89"])
def arm(request) -> adaptarm.Robot:
    return adaptarm.robots.demo_arm() if request.param == "demo" else adaptarm.robots.kco89_arm()


def good_args(arm: adaptarm.Robot, method: str) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    return {a: rng.uniform(-0.5, 0.5, arm.dof) for a in METHODS[method]}


def test_the_methods_table_covers_every_array_method():
    public = {m for m in dir(adaptarm.Robot) if not m.startswith("_")}
    not_array = {"from_urdf", "from_urdf_string", "name", "dof", "joint_names", "num_parameters", "parameter_names", "parameters", "base_parameters", "base_form"}
    # the frame methods' errors (closed-form arms have no frames) are provoked in test_frames.py
    not_array |= {"frame_names", "frame_id", "frame_placement", "frame_jacobian", "frame_bias_acceleration", "add_frame"}
    assert public - not_array == set(METHODS)


@pytest.mark.parametrize("method", METHODS)
def test_good_arguments_work_as_lists_keywords_and_int_arrays(arm, method):
    args = good_args(arm, method)
    fn = getattr(arm, method)
    ref = fn(**args)
    np.testing.assert_array_equal(fn(*[list(v) for v in args.values()]), ref)
    ints = {k: np.zeros(arm.dof, dtype=np.int64) for k in args}
    fn(**ints)
    # non-contiguous views are fine too
    strided = {k: np.repeat(v, 2)[::2] for k, v in args.items()}
    np.testing.assert_array_equal(fn(**strided), ref)
    out = fn(**args)
    if isinstance(out, np.ndarray):
        assert out.dtype == np.float64
        assert out.flags.c_contiguous


@pytest.mark.parametrize(("method", "argument"), CASES)
@pytest.mark.parametrize("bad", ["long", "short", "matrix", "scalar", "empty"])
def test_wrong_shape_raises_shape_error_with_expected_and_actual(arm, method, argument, bad):
    n = arm.dof
    args = good_args(arm, method)
    value, actual = {
        "long": (np.zeros(n + 1), f"({n + 1},)"),
        "short": (np.zeros(n - 1), f"({n - 1},)"),
        "matrix": (np.zeros((n, 1)), f"({n}, 1)"),
        "scalar": (0.5, "()"),
        "empty": ([], "(0,)"),
    }[bad]
    args[argument] = value
    with pytest.raises(adaptarm.ShapeError) as info:
        getattr(arm, method)(**args)
    e = info.value
    assert isinstance(e, ValueError)
    # a 2-D first argument of a batched method is n rows of the wrong width
    expected = f"({n}, {n})" if bad == "matrix" and method in BATCHED and argument == METHODS[method][0] else f"({n},)"
    assert (e.argument, e.expected, e.actual) == (argument, expected, actual)
    assert str(e) == f"{argument} has shape {actual}; expected {expected}"


@pytest.mark.parametrize(("method", "argument"), CASES)
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_non_finite_raises_non_finite_error(arm, method, argument, value):
    args = good_args(arm, method)
    args[argument] = args[argument].copy()
    args[argument][1] = value
    with pytest.raises(adaptarm.NonFiniteError) as info:
        getattr(arm, method)(**args)
    e = info.value
    assert isinstance(e, ValueError)
    assert (e.argument, e.index) == (argument, 1)
    assert argument in str(e) and "index 1" in str(e)


@pytest.mark.parametrize("method", METHODS)
def test_not_numbers_raise_type_error(arm, method):
    args = good_args(arm, method)
    first = METHODS[method][0]
    args[first] = ["a"] * arm.dof
    with pytest.raises((TypeError, ValueError), match=first):
        getattr(arm, method)(**args)


def test_missing_and_unknown_keyword_arguments(arm):
    with pytest.raises(TypeError):
        arm.rnea(np.zeros(arm.dof), np.zeros(arm.dof))
    with pytest.raises(TypeError):
        arm.rnea(q=np.zeros(arm.dof), qd=np.zeros(arm.dof), acc=np.zeros(arm.dof))


def test_base_parameter_regressor_checks_shapes_and_robot():
    arm = adaptarm.robots.kco89_arm()
    bp = arm.base_parameters()
    z = np.zeros(2)
    with pytest.raises(adaptarm.ShapeError, match="qdd_r"):
        bp.regressor(arm, z, z, z, np.zeros(3))
    with pytest.raises(adaptarm.NonFiniteError, match="qd"):
        bp.regressor(arm, z, [0, np.nan], z, z)
    with pytest.raises(adaptarm.ShapeError, match="robot parameters"):
        bp.regressor(adaptarm.robots.pt01_arm(), z, z, z, z)
    with pytest.raises(adaptarm.ShapeError, match="theta"):
        bp.project(np.zeros(3))
    with pytest.raises(TypeError):
        bp.regressor("not a robot", z, z, z, z)


@pytest.mark.parametrize("tol", [0.0, -1.0, 1.0, 2.0, float("nan")])
def test_base_parameter_tolerance_out_of_range(tol):
    with pytest.raises(adaptarm.OptionError) as info:
        adaptarm.robots.kco89_arm().base_parameters(tol=tol)
    assert info.value.name == "tol"
    assert isinstance(info.value, ValueError)


def test_robot_cannot_be_constructed_directly():
    with pytest.raises(TypeError):
        adaptarm.Robot()


def test_singular_mass_matrix_raises_dynamics_error():
    # one joint carrying a massless, inertia-free link: H = 0
    text = urdf("massless", [Link("base", inertia=None), Link("l1", mass=0.0, inertia=(0, 0, 0, 0, 0, 0))], [Joint("j1", "base", "l1")])
    arm = adaptarm.Robot.from_urdf_string(text)
    np.testing.assert_array_equal(arm.mass_matrix([0.0]), [[0.0]])
    with pytest.raises(adaptarm.DynamicsError) as info:
        arm.forward_dynamics([0.0], [0.0], [1.0])
    assert isinstance(info.value, ValueError)
    assert "positive definite" in str(info.value)


# URDF problems ----------------------------------------------------------------------------------


def load(text: str, tmp_path) -> adaptarm.Robot:
    """Load through both entry points; they must agree on success and on the error."""
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    try:
        from_text = adaptarm.Robot.from_urdf_string(text)
    except adaptarm.AdaptarmError as e:
        with pytest.raises(type(e)) as again:
            adaptarm.Robot.from_urdf(path)
        # the file loader may add the path; the reason is the same
        assert str(e).split(": ", 1)[-1] in str(again.value)
        raise
    from_file = adaptarm.Robot.from_urdf(str(path))
    assert from_file.joint_names == from_text.joint_names
    return from_file


def test_valid_chain_loads(tmp_path):
    arm = load(chain(3), tmp_path)
    assert arm.dof == 3
    assert arm.name == "chain"
    assert arm.joint_names == ["j1", "j2", "j3"]
    assert repr(arm) == 'Robot(name="chain", dof=3, num_parameters=30)'


@pytest.mark.parametrize(
    "text",
    ["", "not xml at all", "<robot name='x'>", "<robot name='x'><link name='a'></robot>", "<robt/>"],
)
def test_malformed_urdf(text, tmp_path):
    with pytest.raises(adaptarm.UrdfError):
        load(text, tmp_path)


def test_missing_file():
    with pytest.raises(adaptarm.UrdfError) as info:
        adaptarm.Robot.from_urdf("/nonexistent/dir/arm.urdf")
    assert "/nonexistent/dir/arm.urdf" in str(info.value)


def test_path_like_is_accepted(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text(chain(2))
    assert adaptarm.Robot.from_urdf(path).dof == 2


def test_cycle_is_a_tree_error(tmp_path):
    links = [Link("a"), Link("b"), Link("c")]
    joints = [Joint("ab", "a", "b"), Joint("bc", "b", "c"), Joint("ca", "c", "a")]
    with pytest.raises(adaptarm.TreeError):
        load(urdf("cycle", links, joints), tmp_path)


def test_link_with_two_parents_is_a_tree_error(tmp_path):
    links = [Link("base", inertia=None), Link("a"), Link("b")]
    joints = [Joint("j1", "base", "a"), Joint("j2", "base", "b"), Joint("j3", "a", "b")]
    with pytest.raises(adaptarm.TreeError) as info:
        load(urdf("two_parents", links, joints), tmp_path)
    assert "b" in str(info.value)


def test_several_roots_is_a_tree_error_naming_them(tmp_path):
    links = [Link("base1", inertia=None), Link("a"), Link("base2", inertia=None), Link("b")]
    joints = [Joint("j1", "base1", "a"), Joint("j2", "base2", "b")]
    with pytest.raises(adaptarm.TreeError) as info:
        load(urdf("two_roots", links, joints), tmp_path)
    assert "base1" in str(info.value) and "base2" in str(info.value)


def test_unknown_link_names_joint_and_link(tmp_path):
    links = [Link("base", inertia=None), Link("a")]
    joints = [Joint("j1", "base", "a"), Joint("j2", "a", "ghost")]
    with pytest.raises(adaptarm.TreeError) as info:
        load(urdf("unknown", links, joints), tmp_path)
    assert (info.value.joint, info.value.link) == ("j2", "ghost")


def test_zero_axis_names_the_joint(tmp_path):
    links = [Link("base", inertia=None), Link("a")]
    joints = [Joint("bad_joint", "base", "a", axis=(0.0, 0.0, 0.0))]
    with pytest.raises(adaptarm.ModelError) as info:
        load(urdf("zero_axis", links, joints), tmp_path)
    assert info.value.joint == "bad_joint"
    assert "bad_joint" in str(info.value)


def test_negative_mass_names_the_link(tmp_path):
    with pytest.raises(adaptarm.ModelError) as info:
        load(chain(2, l2=Link("l2", mass=-1.0)), tmp_path)
    assert info.value.link == "l2"
    assert "mass" in str(info.value)


def test_inertia_not_positive_definite_names_the_link(tmp_path):
    bad = Link("l2", inertia=(0.01, 0.0, 0.0, 0.01, 0.0, -0.01))
    with pytest.raises(adaptarm.ModelError) as info:
        load(chain(2, l2=bad), tmp_path)
    assert info.value.link == "l2"
    assert "positive" in str(info.value)


def test_inertia_breaking_the_triangle_inequality_names_the_link(tmp_path):
    bad = Link("l1", inertia=(0.01, 0.0, 0.0, 0.01, 0.0, 0.05))
    with pytest.raises(adaptarm.ModelError) as info:
        load(chain(2, l1=bad), tmp_path)
    assert info.value.link == "l1"
    assert "triangle" in str(info.value)


@pytest.mark.parametrize("value", ["nan", "inf"])
def test_non_finite_numbers_in_the_description(value, tmp_path):
    with pytest.raises(adaptarm.ModelError) as info:
        load(chain(2, l1=Link("l1", mass=value)), tmp_path)
    assert (info.value.what, info.value.name) == ("mass", "l1")
    links = [Link("base", inertia=None), Link("a")]
    with pytest.raises(adaptarm.ModelError) as info:
        load(urdf("nan_origin", links, [Joint("j", "base", "a", xyz=(value, "0", "0"))]), tmp_path)
    assert info.value.name == "j"
    assert "origin" in str(info.value)


def test_unsupported_joint_type_names_the_joint(tmp_path):
    links = [Link("base", inertia=None), Link("a")]
    joints = [Joint("free", "base", "a", kind="floating")]
    with pytest.raises(adaptarm.UrdfError) as info:
        load(urdf("floating", links, joints), tmp_path)
    assert "free" in str(info.value)


def test_no_moving_joint(tmp_path):
    links = [Link("base", inertia=None), Link("a")]
    joints = [Joint("weld", "base", "a", kind="fixed")]
    with pytest.raises(adaptarm.UrdfError):
        load(urdf("welded", links, joints), tmp_path)


def test_exception_hierarchy():
    for cls in (adaptarm.ShapeError, adaptarm.NonFiniteError, adaptarm.UrdfError, adaptarm.DynamicsError, adaptarm.OptionError):
        assert issubclass(cls, adaptarm.AdaptarmError)
    assert issubclass(adaptarm.AdaptarmError, ValueError)
    assert issubclass(adaptarm.TreeError, adaptarm.UrdfError)
    assert issubclass(adaptarm.ModelError, adaptarm.UrdfError)
    assert adaptarm.ShapeError.__module__ == "adaptarm"
