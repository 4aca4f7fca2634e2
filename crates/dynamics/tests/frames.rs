//! Frames: the Jacobian against finite differences of the placement, `J' q'` against finite
//! differences of `J(q) q'` along the motion, the three references against each other, frames kept
//! through `Model::locked` and `with_parameters`, frames read from URDF, and every documented error.

mod common;

use adaptarm_dynamics::base_parameters::{BaseParameterArm, SplitMix64};
use adaptarm_dynamics::frames::Placement;
use adaptarm_dynamics::spatial::rpy;
use adaptarm_dynamics::urdf::model_from_urdf_str;
use adaptarm_dynamics::{Dynamics, DynamicsError, FrameKind, Kco89Arm, Model, Reference, Workspace};
use nalgebra::{DMatrix, Matrix3, Vector3, Vector6};

/// A branched random tree (prismatic joints and general axes among its joints) with an added frame
/// at a random offset on every body and one on the root.
fn tree_with_frames(seed: u64) -> Model {
    let mut m = common::random_tree(7, seed);
    let mut rng = SplitMix64::new(seed ^ 0xF4A3);
    for b in 0..m.dof() {
        let link = m.frame_id_of_kind(&format!("b{b}"), FrameKind::Link).unwrap();
        let pose = (rpy(rng.uniform(-3.0, 3.0), rng.uniform(-1.5, 1.5), rng.uniform(-3.0, 3.0)), random_vector(&mut rng, 0.4));
        m.add_frame(&format!("tool{b}"), link, pose).unwrap();
    }
    m.add_frame("on_root", 0, (rpy(0.1, 0.2, 0.3), Vector3::new(0.5, -0.2, 0.1))).unwrap();
    m
}

fn random_vector(rng: &mut SplitMix64, s: f64) -> Vector3<f64> {
    Vector3::new(rng.uniform(-s, s), rng.uniform(-s, s), rng.uniform(-s, s))
}

fn placement(m: &Model, ws: &mut Workspace, q: &[f64], f: usize) -> Placement {
    m.frame_placement(ws, q, f).unwrap()
}

fn jacobian(m: &Model, ws: &mut Workspace, q: &[f64], f: usize, r: Reference) -> DMatrix<f64> {
    let mut j = DMatrix::from_element(6, m.dof(), f64::NAN);
    m.frame_jacobian(ws, q, f, r, &mut j).unwrap();
    j
}

fn bias(m: &Model, ws: &mut Workspace, q: &[f64], qd: &[f64], f: usize, r: Reference) -> Vector6<f64> {
    let mut out = [f64::NAN; 6];
    m.frame_bias_acceleration(ws, q, qd, f, r, &mut out).unwrap();
    Vector6::from_column_slice(&out)
}

fn shifted(q: &[f64], dir: &[f64], h: f64) -> Vec<f64> {
    q.iter().zip(dir).map(|(a, b)| a + h * b).collect()
}

/// `(lin, ang)` of a 6-vector laid out linear first.
fn split(v: &Vector6<f64>) -> (Vector3<f64>, Vector3<f64>) {
    (v.fixed_rows::<3>(0).into_owned(), v.fixed_rows::<3>(3).into_owned())
}

fn stack(lin: &Vector3<f64>, ang: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)
}

/// `vee(dR R^T)`: the angular velocity of a rotation whose rate is `dr`.
fn angular_velocity(dr: &Matrix3<f64>, r: &Matrix3<f64>) -> Vector3<f64> {
    let w = dr * r.transpose();
    Vector3::new(w[(2, 1)] - w[(1, 2)], w[(0, 2)] - w[(2, 0)], w[(1, 0)] - w[(0, 1)]) * 0.5
}

fn assert_close6(a: &Vector6<f64>, b: &Vector6<f64>, tol: f64, what: &str) {
    let scale = 1.0f64.max(b.abs().max());
    assert!((a - b).abs().max() <= tol * scale, "{what}:\n{a}\nvs\n{b}");
}

#[test]
fn world_aligned_jacobian_is_the_derivative_of_the_placement() {
    for seed in [1, 2, 3] {
        let m = tree_with_frames(seed);
        let mut ws = m.workspace();
        let mut rng = SplitMix64::new(seed);
        let q = common::random_vec(&mut rng, m.dof(), 2.0);
        for f in 0..m.frames().len() {
            let j = jacobian(&m, &mut ws, &q, f, Reference::LocalWorldAligned);
            let (r0, _) = placement(&m, &mut ws, &q, f);
            for k in 0..m.dof() {
                // central differences of the frame origin and orientation along q_k
                let h = 1e-6;
                let mut e = vec![0.0; m.dof()];
                e[k] = 1.0;
                let (r_plus, p_plus) = placement(&m, &mut ws, &shifted(&q, &e, h), f);
                let (r_minus, p_minus) = placement(&m, &mut ws, &shifted(&q, &e, -h), f);
                let v = (p_plus - p_minus) / (2.0 * h);
                let w = angular_velocity(&((r_plus - r_minus) / (2.0 * h)), &r0);
                let column = Vector6::from_iterator(j.column(k).iter().copied());
                assert!(column.iter().all(|x| x.is_finite()), "every entry written");
                assert_close6(&column, &stack(&v, &w), 1e-8, &format!("seed {seed} frame {} column {k}", m.frames()[f].name));
            }
        }
    }
}

#[test]
fn world_and_local_jacobians_are_the_world_aligned_one_moved_and_rotated() {
    let m = tree_with_frames(4);
    let mut ws = m.workspace();
    let mut rng = SplitMix64::new(40);
    let q = common::random_vec(&mut rng, m.dof(), 2.0);
    let qd = common::random_vec(&mut rng, m.dof(), 2.0);
    for f in 0..m.frames().len() {
        let (r, p) = placement(&m, &mut ws, &q, f);
        let qd_vec = nalgebra::DVector::from_column_slice(&qd);
        let lwa = Vector6::from_iterator((jacobian(&m, &mut ws, &q, f, Reference::LocalWorldAligned) * &qd_vec).iter().copied());
        let world = Vector6::from_iterator((jacobian(&m, &mut ws, &q, f, Reference::World) * &qd_vec).iter().copied());
        let local = Vector6::from_iterator((jacobian(&m, &mut ws, &q, f, Reference::Local) * &qd_vec).iter().copied());
        let (v_p, w) = split(&lwa);
        // world: the velocity of the body point at the world origin, v_p + w x (0 - p)
        assert_close6(&world, &stack(&(v_p - w.cross(&p)), &w), 1e-12, "world");
        // local: the frame's own axes
        assert_close6(&local, &stack(&(r.transpose() * v_p), &(r.transpose() * w)), 1e-12, "local");
    }
}

#[test]
fn bias_acceleration_is_the_derivative_of_the_jacobian_along_the_motion() {
    for seed in [5, 6] {
        let m = tree_with_frames(seed);
        let mut ws = m.workspace();
        let mut rng = SplitMix64::new(seed);
        let q = common::random_vec(&mut rng, m.dof(), 2.0);
        let qd = common::random_vec(&mut rng, m.dof(), 1.5);
        let qd_vec = nalgebra::DVector::from_column_slice(&qd);
        let h = 1e-6;
        for f in 0..m.frames().len() {
            let name = &m.frames()[f].name;
            // d/dt (J(q) q') at fixed q', by central differences of J along q' (a different
            // computation: the Jacobian only, no velocity or acceleration recursion)
            let rate = |r: Reference, ws: &mut Workspace| {
                let plus = jacobian(&m, ws, &shifted(&q, &qd, h), f, r) * &qd_vec;
                let minus = jacobian(&m, ws, &shifted(&q, &qd, -h), f, r) * &qd_vec;
                Vector6::from_iterator(((plus - minus) / (2.0 * h)).iter().copied())
            };
            let lwa = bias(&m, &mut ws, &q, &qd, f, Reference::LocalWorldAligned);
            assert_close6(&lwa, &rate(Reference::LocalWorldAligned, &mut ws), 1e-7, &format!("LWA bias, seed {seed} frame {name}"));
            // world (Pinocchio's classical acceleration of the point at the world origin):
            // d/dt(J^W) q' + (w x v_o, 0)
            let world_velocity = Vector6::from_iterator((jacobian(&m, &mut ws, &q, f, Reference::World) * &qd_vec).iter().copied());
            let (v_o, w) = split(&world_velocity);
            let world = bias(&m, &mut ws, &q, &qd, f, Reference::World);
            let expect = rate(Reference::World, &mut ws) + stack(&w.cross(&v_o), &Vector3::zeros());
            assert_close6(&world, &expect, 1e-7, &format!("world bias, seed {seed} frame {name}"));
            // local: the world-aligned acceleration in the frame's axes
            let (r, _) = placement(&m, &mut ws, &q, f);
            let (lin, ang) = split(&lwa);
            let local = bias(&m, &mut ws, &q, &qd, f, Reference::Local);
            assert_close6(&local, &stack(&(r.transpose() * lin), &(r.transpose() * ang)), 1e-12, "local bias");
        }
    }
}

#[test]
fn frame_origin_acceleration_is_j_qdd_plus_bias() {
    // along q(t) = q + t q' + t^2/2 q'', the second difference of the frame origin
    let m = tree_with_frames(7);
    let mut ws = m.workspace();
    let mut rng = SplitMix64::new(70);
    let q = common::random_vec(&mut rng, m.dof(), 2.0);
    let qd = common::random_vec(&mut rng, m.dof(), 1.5);
    let qdd = common::random_vec(&mut rng, m.dof(), 3.0);
    let at = |t: f64| -> Vec<f64> { (0..m.dof()).map(|i| q[i] + t * qd[i] + 0.5 * t * t * qdd[i]).collect() };
    let h = 1e-4;
    for f in 0..m.frames().len() {
        let j = jacobian(&m, &mut ws, &q, f, Reference::LocalWorldAligned);
        let b = bias(&m, &mut ws, &q, &qd, f, Reference::LocalWorldAligned);
        let acc = Vector6::from_iterator((j * nalgebra::DVector::from_column_slice(&qdd)).iter().copied()) + b;
        let (_, p_plus) = placement(&m, &mut ws, &at(h), f);
        let (_, p0) = placement(&m, &mut ws, &at(0.0), f);
        let (_, p_minus) = placement(&m, &mut ws, &at(-h), f);
        let fd = (p_plus - 2.0 * p0 + p_minus) / (h * h);
        let (lin, _) = split(&acc);
        assert!((lin - fd).abs().max() <= 1e-5 * 1f64.max(fd.abs().max()), "frame {}: {lin} vs {fd}", m.frames()[f].name);
    }
}

#[test]
fn frame_kinematics_gives_what_the_three_calls_give() {
    let m = tree_with_frames(8);
    let mut ws = m.workspace();
    let mut rng = SplitMix64::new(80);
    let q = common::random_vec(&mut rng, m.dof(), 2.0);
    let qd = common::random_vec(&mut rng, m.dof(), 2.0);
    for f in 0..m.frames().len() {
        for r in Reference::ALL {
            let mut j = DMatrix::zeros(6, m.dof());
            let mut b = [0.0; 6];
            let pose = m.frame_kinematics(&mut ws, &q, &qd, f, r, &mut j, &mut b).unwrap();
            assert_eq!(pose, placement(&m, &mut ws, &q, f));
            assert_eq!(j, jacobian(&m, &mut ws, &q, f, r));
            assert_eq!(Vector6::from_column_slice(&b), bias(&m, &mut ws, &q, &qd, f, r));
        }
    }
}

#[test]
fn frames_off_the_frame_path_have_zero_columns_and_root_frames_do_not_move() {
    let m = tree_with_frames(9);
    let mut ws = m.workspace();
    let q = vec![0.4; m.dof()];
    for (f, frame) in m.frames().iter().enumerate() {
        let j = jacobian(&m, &mut ws, &q, f, Reference::World);
        for k in 0..m.dof() {
            let moves = frame.body.is_some_and(|b| m.ancestors_of(b).contains(&k));
            if !moves {
                assert!(j.column(k).iter().all(|x| *x == 0.0), "frame {} column {k}", frame.name);
            }
        }
    }
    let root = m.frame_id("on_root").unwrap();
    assert_eq!(m.frames()[root].body, None);
    let (r, p) = placement(&m, &mut ws, &q, root);
    assert!((r - rpy(0.1, 0.2, 0.3)).abs().max() < 1e-15 && (p - Vector3::new(0.5, -0.2, 0.1)).norm() < 1e-15);
    assert_eq!(bias(&m, &mut ws, &q, &q, root, Reference::LocalWorldAligned), Vector6::zeros());
}

#[test]
fn added_frames_compose_with_their_parent_frame() {
    let mut m = tree_with_frames(10);
    let mut ws = m.workspace();
    let q = vec![0.3; m.dof()];
    let parent = m.frame_id("tool3").unwrap();
    let offset = (rpy(0.5, -0.3, 1.2), Vector3::new(0.1, 0.2, -0.3));
    let child = m.add_frame("grasp", parent, offset).unwrap();
    assert_eq!(m.frames()[child].kind, FrameKind::Operational);
    assert_eq!(m.frames()[child].parent_frame, Some(parent));
    assert_eq!(m.frames()[child].body, m.frames()[parent].body);
    let (r_p, p_p) = placement(&m, &mut ws, &q, parent);
    let (r_c, p_c) = placement(&m, &mut ws, &q, child);
    assert!((r_c - r_p * offset.0).abs().max() < 1e-14);
    assert!((p_c - (p_p + r_p * offset.1)).norm() < 1e-14);
}

/// The frames of `full` at `q_full` against those of `reduced` (the same model with joint `locked`
/// locked at `q_full[locked]`) at the other positions: same names and order, same placements,
/// Jacobian columns of the kept joints and bias accelerations with the locked joint at rest.
fn assert_frames_kept(full: &Model, reduced: &Model, locked: usize, q_full: &[f64], qd_full: &[f64]) {
    let mut ws_full = full.workspace();
    let mut ws = reduced.workspace();
    let keep: Vec<usize> = (0..full.dof()).filter(|&k| k != locked).collect();
    let q: Vec<f64> = keep.iter().map(|&k| q_full[k]).collect();
    let qd: Vec<f64> = keep.iter().map(|&k| qd_full[k]).collect();
    let mut qd_rest = qd_full.to_vec();
    qd_rest[locked] = 0.0;
    assert_eq!(full.frames().len(), reduced.frames().len());
    for (f, (a, b)) in full.frames().iter().zip(reduced.frames()).enumerate() {
        assert_eq!((&a.name, a.parent_frame), (&b.name, b.parent_frame));
        let locked_joint = a.kind == FrameKind::Joint && a.body == Some(locked);
        assert_eq!(b.kind, if locked_joint { FrameKind::FixedJoint } else { a.kind }, "frame {}", a.name);
        let (r0, p0) = placement(full, &mut ws_full, q_full, f);
        let (r1, p1) = placement(reduced, &mut ws, &q, f);
        assert!((r0 - r1).abs().max() < 1e-13 && (p0 - p1).norm() < 1e-13, "placement of {}", a.name);
        for r in Reference::ALL {
            let j0 = jacobian(full, &mut ws_full, q_full, f, r);
            let j1 = jacobian(reduced, &mut ws, &q, f, r);
            for (c, &k) in keep.iter().enumerate() {
                assert!((j0.column(k) - j1.column(c)).abs().max() < 1e-12, "{} column {k} ({r:?})", a.name);
            }
            let b0 = bias(full, &mut ws_full, q_full, &qd_rest, f, r);
            let b1 = bias(reduced, &mut ws, &q, &qd, f, r);
            assert_close6(&b1, &b0, 1e-12, &format!("bias of {} ({r:?})", a.name));
        }
    }
}

#[test]
fn locking_a_joint_moves_its_frames_to_the_parent_body() {
    let m = tree_with_frames(11);
    let mut rng = SplitMix64::new(110);
    let q = common::random_vec(&mut rng, m.dof(), 2.0);
    let qd = common::random_vec(&mut rng, m.dof(), 2.0);
    // a joint in the middle (its body has children), a leaf, and the first joint (merged into the root)
    for locked in [1, m.dof() - 1, 0] {
        let name = m.joint_names[locked].clone();
        let reduced = m.locked(&[(&name, q[locked])]).unwrap();
        assert_frames_kept(&m, &reduced, locked, &q, &qd);
    }
    // with_parameters keeps the frames as they are
    let scaled: Vec<f64> = m.parameters().iter().map(|p| 1.5 * p).collect();
    assert_eq!(m.with_parameters(&scaled).unwrap().frames(), m.frames());
}

/// A chain with fixed joints: base -(fixed)- mount -(rev j1)- l1 -(fixed)- l1_tip -(rev j2)- l2
/// -(fixed)- tool, and a link `l2` shared as the name of a fixed joint.
fn urdf_with_fixed_joints() -> String {
    let inertial = r#"<inertial><origin xyz="0.1 0 0"/><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>"#;
    format!(
        r#"<robot name="fixed">
        <link name="base"/><link name="mount"/>
        <link name="l1">{inertial}</link><link name="l1_tip">{inertial}</link>
        <link name="l2">{inertial}</link><link name="tool"/>
        <joint name="mount_joint" type="fixed"><origin xyz="0 0 0.5" rpy="0 0 0.3"/><parent link="base"/><child link="mount"/></joint>
        <joint name="j1" type="revolute"><origin xyz="0 0 0.1"/><parent link="mount"/><child link="l1"/><axis xyz="0 0 1"/>
          <limit lower="-2" upper="2" effort="10" velocity="1"/></joint>
        <joint name="tip" type="fixed"><origin xyz="0.4 0 0" rpy="0.2 0 0"/><parent link="l1"/><child link="l1_tip"/></joint>
        <joint name="j2" type="continuous"><origin xyz="0.1 0 0" rpy="0 0.4 0"/><parent link="l1_tip"/><child link="l2"/><axis xyz="0 1 0"/></joint>
        <joint name="l2" type="fixed"><origin xyz="0.3 0.1 0" rpy="0 0 -0.5"/><parent link="l2"/><child link="tool"/></joint>
        </robot>"#
    )
}

#[test]
fn urdf_links_and_joints_become_frames_in_traversal_order() {
    let m = model_from_urdf_str(&urdf_with_fixed_joints()).unwrap();
    let listed: Vec<(&str, FrameKind, Option<usize>, Option<usize>)> =
        m.frames().iter().map(|f| (f.name.as_str(), f.kind, f.body, f.parent_frame)).collect();
    use FrameKind::*;
    assert_eq!(
        listed,
        vec![
            ("base", Link, None, None),
            ("mount_joint", FixedJoint, None, Some(0)),
            ("mount", Link, None, Some(1)),
            ("j1", Joint, Some(0), Some(2)),
            ("l1", Link, Some(0), Some(3)),
            ("tip", FixedJoint, Some(0), Some(4)),
            ("l1_tip", Link, Some(0), Some(5)),
            ("j2", Joint, Some(1), Some(6)),
            ("l2", Link, Some(1), Some(7)),
            ("l2", FixedJoint, Some(1), Some(8)),
            ("tool", Link, Some(1), Some(9)),
        ]
    );
    // placements compose the URDF origins: tool at q = 0
    let mut ws = m.workspace();
    let (r, p) = placement(&m, &mut ws, &[0.0, 0.0], m.frame_id("tool").unwrap());
    let chain = [
        (rpy(0.0, 0.0, 0.3), Vector3::new(0.0, 0.0, 0.5)),
        (Matrix3::identity(), Vector3::new(0.0, 0.0, 0.1)),
        (rpy(0.2, 0.0, 0.0), Vector3::new(0.4, 0.0, 0.0)),
        (rpy(0.0, 0.4, 0.0), Vector3::new(0.1, 0.0, 0.0)),
        (rpy(0.0, 0.0, -0.5), Vector3::new(0.3, 0.1, 0.0)),
    ];
    let (mut r_e, mut p_e) = (Matrix3::identity(), Vector3::zeros());
    for (ro, po) in chain {
        p_e += r_e * po;
        r_e *= ro;
    }
    assert!((r - r_e).abs().max() < 1e-14 && (p - p_e).norm() < 1e-14);
    // a name shared by a link and a joint needs its kind; the error names both kinds
    match m.frame_id("l2") {
        Err(DynamicsError::AmbiguousFrame { frame, kinds }) => assert_eq!((frame.as_str(), kinds.as_str()), ("l2", "link, fixed_joint")),
        other => panic!("expected AmbiguousFrame, got {other:?}"),
    }
    assert_eq!(m.frame_id_of_kind("l2", Link).unwrap(), 8);
    assert_eq!(m.frame_id_of_kind("l2", FixedJoint).unwrap(), 9);
    assert!(matches!(m.frame_id_of_kind("l2", Joint), Err(DynamicsError::UnknownFrame { .. })));
}

#[test]
fn bad_input_is_an_error_naming_what_was_wrong() {
    let mut m = tree_with_frames(12);
    let n = m.dof();
    let mut ws = m.workspace();
    let q = vec![0.1; n];
    let mut j = DMatrix::zeros(6, n);
    let mut b = [0.0; 6];
    // unknown name: the closest names are listed
    match m.frame_id("tool_3") {
        Err(DynamicsError::UnknownFrame { frame, allowed }) => {
            assert_eq!(frame, "'tool_3'");
            assert!(allowed.contains("'tool3' (operational)"), "{allowed}");
        }
        other => panic!("expected UnknownFrame, got {other:?}"),
    }
    let count = m.frames().len();
    let e = m.frame_placement(&mut ws, &q, count).unwrap_err();
    assert!(matches!(&e, DynamicsError::UnknownFrame { frame, .. } if *frame == format!("#{count}")), "{e}");
    assert!(e.to_string().contains(&format!("0 to {}", count - 1)), "{e}");
    // lengths, finiteness, output shapes, workspace
    let e = m.frame_jacobian(&mut ws, &q[1..], 0, Reference::World, &mut j).unwrap_err();
    assert!(matches!(e, DynamicsError::Shape { ref argument, .. } if argument == "q"), "{e}");
    let mut nan = q.clone();
    nan[2] = f64::NAN;
    let e = m.frame_bias_acceleration(&mut ws, &q, &nan, 0, Reference::World, &mut b).unwrap_err();
    assert!(matches!(e, DynamicsError::NonFiniteInput { ref argument, index: 2, .. } if argument == "qd"), "{e}");
    let e = m.frame_placement(&mut ws, &nan, 0).unwrap_err();
    assert!(matches!(e, DynamicsError::NonFiniteInput { ref argument, .. } if argument == "q"), "{e}");
    let mut wide = DMatrix::zeros(6, n + 1);
    let e = m.frame_jacobian(&mut ws, &q, 0, Reference::World, &mut wide).unwrap_err();
    assert!(matches!(e, DynamicsError::Shape { ref argument, .. } if argument == "jacobian"), "{e}");
    let e = m.frame_kinematics(&mut ws, &q, &q, 0, Reference::World, &mut j, &mut [0.0; 5]).unwrap_err();
    assert!(matches!(e, DynamicsError::Shape { ref argument, .. } if argument == "bias"), "{e}");
    let e = m.frame_placement(&mut Workspace::new(n + 2), &q, 0).unwrap_err();
    assert!(matches!(e, DynamicsError::Shape { ref argument, .. } if argument == "workspace"), "{e}");
    // add_frame: a used name, an empty one, a bad parent, a bad rotation, NaN
    let pose = (Matrix3::identity(), Vector3::zeros());
    assert!(matches!(m.add_frame("b2", 0, pose), Err(DynamicsError::DuplicateFrame { ref frame }) if frame == "b2"));
    assert!(matches!(m.add_frame("", 0, pose), Err(DynamicsError::DuplicateFrame { .. })));
    assert!(matches!(m.add_frame("x", count + 5, pose), Err(DynamicsError::UnknownFrame { .. })));
    let e = m.add_frame("x", 0, (Matrix3::identity() * 1.1, Vector3::zeros())).unwrap_err();
    assert!(matches!(e, DynamicsError::BadOption { .. }) && e.to_string().contains("rotation"), "{e}");
    let e = m.add_frame("x", 0, (Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0)), Vector3::zeros())).unwrap_err();
    assert!(matches!(e, DynamicsError::BadOption { .. }), "a reflection is no rotation: {e}");
    let e = m.add_frame("x", 0, (Matrix3::identity(), Vector3::new(0.0, f64::INFINITY, 0.0))).unwrap_err();
    assert!(matches!(e, DynamicsError::NonFiniteInput { .. }), "{e}");
    assert_eq!(m.frames().len(), count, "no failed call added a frame");
}

#[test]
fn frames_are_reached_through_the_dynamics_interface() {
    let m = tree_with_frames(13);
    let frames = m.frames().to_vec();
    let arm: std::sync::Arc<dyn Dynamics> = std::sync::Arc::new(m);
    assert_eq!(arm.kinematics().map(|k| k.frames().to_vec()), Some(frames.clone()));
    // a base-parameter arm keeps its inner arm's kinematics, and its workspace serves them
    let base = BaseParameterArm::new(arm).unwrap();
    let model = base.kinematics().expect("a base-parameter arm of a tree has its kinematics");
    assert_eq!(model.frames(), &frames[..]);
    let mut ws = base.workspace();
    let mut j = DMatrix::zeros(6, base.dof());
    model.frame_jacobian(&mut ws, &vec![0.2; base.dof()], frames.len() - 2, Reference::World, &mut j).unwrap();
    // a closed-form arm has none
    assert!(Kco89Arm::paper().kinematics().is_none());
}
