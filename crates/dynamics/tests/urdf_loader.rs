//! The URDF loader on small hand-written descriptions: structure, inertias, fixed-joint merging,
//! every documented error, and mutated input that must never make it panic.

use adaptarm_dynamics::spatial::rpy;
use adaptarm_dynamics::urdf::{model_from_urdf_file, model_from_urdf_str};
use adaptarm_dynamics::{DynamicsError, JointKind, Model};
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

fn load(text: &str) -> Model {
    match model_from_urdf_str(text) {
        Ok(m) => m,
        Err(e) => panic!("expected a model, got error: {e}"),
    }
}

fn load_err(text: &str) -> DynamicsError {
    match model_from_urdf_str(text) {
        Ok(m) => panic!("expected an error, got a model with joints {:?}", m.joint_names),
        Err(e) => e,
    }
}

fn assert_close(a: &[f64], b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths differ");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!((x - y).abs() <= tol, "{what}[{i}]: {x} vs {y} (tolerance {tol})");
    }
}

fn assert_mat_close(a: &Matrix3<f64>, b: &Matrix3<f64>, tol: f64, what: &str) {
    assert!((a - b).abs().max() <= tol, "{what}: {a} vs {b}");
}

/// A link with an inertial block.
fn link(name: &str, mass: f64, xyz: &str, rpy: &str, i: [f64; 6]) -> String {
    format!(
        r#"<link name="{name}"><inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{mass}"/>
        <inertia ixx="{}" ixy="{}" ixz="{}" iyy="{}" iyz="{}" izz="{}"/></inertial></link>"#,
        i[0], i[1], i[2], i[3], i[4], i[5]
    )
}

/// A joint with origin and axis.
fn joint(name: &str, kind: &str, parent: &str, child: &str, xyz: &str, rpy: &str, axis: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><origin xyz="{xyz}" rpy="{rpy}"/><parent link="{parent}"/>
        <child link="{child}"/><axis xyz="{axis}"/><limit lower="-2" upper="2" effort="10" velocity="3"/></joint>"#
    )
}

fn robot(name: &str, parts: &[String]) -> String {
    format!("<?xml version=\"1.0\"?>\n<robot name=\"{name}\">\n{}\n</robot>\n", parts.join("\n"))
}

const I1: [f64; 6] = [0.02, 0.001, -0.002, 0.03, 0.003, 0.025];
const I2: [f64; 6] = [0.01, 0.0, 0.0, 0.012, 0.0, 0.008];

fn two_link() -> String {
    robot(
        "two_r",
        &[
            r#"<link name="base"/>"#.to_string(),
            link("l1", 2.0, "0.1 0 0.05", "0 0 0", I1),
            link("l2", 1.5, "0.2 0.01 0", "0 0 0", I2),
            joint("j1", "revolute", "base", "l1", "0 0 0.3", "0 0 0", "0 0 1"),
            joint("j2", "continuous", "l1", "l2", "0.5 0 0", "0.1 -0.2 0.3", "0 1 0"),
        ],
    )
}

/// Standard parameters `[m, m c, I_o]` of a body with inertia `i_c` about its COM `c`, computed by hand.
fn params(m: f64, c: Vector3<f64>, i_c: Matrix3<f64>) -> [f64; 10] {
    let i_o = i_c + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * m;
    [m, m * c.x, m * c.y, m * c.z, i_o[(0, 0)], i_o[(0, 1)], i_o[(1, 1)], i_o[(0, 2)], i_o[(1, 2)], i_o[(2, 2)]]
}

fn sym(i: [f64; 6]) -> Matrix3<f64> {
    Matrix3::new(i[0], i[1], i[2], i[1], i[3], i[4], i[2], i[4], i[5])
}

#[test]
fn two_link_chain_has_joints_placements_inertias_and_limits() {
    let m = load(&two_link());
    assert_eq!(m.name, "two_r");
    assert_eq!(m.root_name, "base");
    assert_eq!(m.dof(), 2);
    assert_eq!(*m.joint_names, vec!["j1", "j2"]);
    let (j1, j2) = (&m.joints[0], &m.joints[1]);
    assert_eq!((&*j1.body_name, &*j2.body_name), ("l1", "l2"));
    assert_eq!((j1.kind, j2.kind), (JointKind::Revolute, JointKind::Revolute));
    assert_eq!((j1.parent, j2.parent), (None, Some(0)));
    assert_close(j1.axis.as_slice(), &[0.0, 0.0, 1.0], 0.0, "axis 1");
    assert_close(j2.axis.as_slice(), &[0.0, 1.0, 0.0], 0.0, "axis 2");
    let (r2, p2) = j2.x_tree.pose();
    assert_mat_close(&r2, &rpy(0.1, -0.2, 0.3), 1e-15, "placement rotation of j2");
    assert_close(p2.as_slice(), &[0.5, 0.0, 0.0], 1e-15, "placement origin of j2");
    let (r1, p1) = j1.x_tree.pose();
    assert_mat_close(&r1, &Matrix3::identity(), 0.0, "placement rotation of j1");
    assert_close(p1.as_slice(), &[0.0, 0.0, 0.3], 0.0, "placement origin of j1");
    let want1 = params(2.0, Vector3::new(0.1, 0.0, 0.05), sym(I1));
    let want2 = params(1.5, Vector3::new(0.2, 0.01, 0.0), sym(I2));
    assert_close(&j1.inertia.to_parameters(), &want1, 1e-15, "parameters of l1");
    assert_close(&j2.inertia.to_parameters(), &want2, 1e-15, "parameters of l2");
    // revolute limits are copied, a continuous joint has no position limits
    assert_eq!(j1.limits, (-2.0, 2.0));
    assert_eq!((j1.effort_limit, j1.velocity_limit), (10.0, 3.0));
    assert_eq!(j2.limits, (f64::NEG_INFINITY, f64::INFINITY));
    assert_eq!((j2.effort_limit, j2.velocity_limit), (10.0, 3.0));
}

#[test]
fn inertial_origin_rotates_the_inertia_into_the_link_frame() {
    let (r, p, y) = (0.4, -0.3, 1.2);
    let text = robot(
        "rot",
        &[
            r#"<link name="base"/>"#.to_string(),
            link("l1", 3.0, "0.1 -0.2 0.3", &format!("{r} {p} {y}"), I1),
            joint("j1", "prismatic", "base", "l1", "0 0 0", "0 0 0", "1 1 0"),
        ],
    );
    let m = load(&text);
    let rot = rpy(r, p, y);
    let want = params(3.0, Vector3::new(0.1, -0.2, 0.3), rot * sym(I1) * rot.transpose());
    assert_close(&m.joints[0].inertia.to_parameters(), &want, 1e-15, "rotated inertia");
    assert_eq!(m.joints[0].kind, JointKind::Prismatic);
    let s = std::f64::consts::FRAC_1_SQRT_2;
    assert_close(m.joints[0].axis.as_slice(), &[s, s, 0.0], 1e-15, "axis is normalised");
}

#[test]
fn missing_axis_is_x_and_missing_limit_is_no_limit_and_mimic_is_independent() {
    let text = r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="ja" type="revolute"><parent link="a"/><child link="b"/></joint>
        <joint name="jb" type="prismatic"><parent link="b"/><child link="c"/>
          <limit lower="-0.1" upper="0.2" effort="5" velocity="0.5"/><mimic joint="ja" multiplier="2"/></joint>
        </robot>"#;
    let m = load(text);
    assert_close(m.joints[0].axis.as_slice(), &[1.0, 0.0, 0.0], 0.0, "default axis");
    assert_eq!(m.joints[0].limits, (f64::NEG_INFINITY, f64::INFINITY));
    assert_eq!(m.joints[0].effort_limit, f64::INFINITY);
    assert_eq!(m.joints[0].velocity_limit, f64::INFINITY);
    assert_eq!(m.dof(), 2);
    assert_eq!(m.joints[1].limits, (-0.1, 0.2));
    // massless links give zero inertia
    assert_eq!(m.joints[0].inertia.to_parameters(), [0.0; 10]);
}

#[test]
fn tree_is_numbered_depth_first_with_siblings_in_joint_name_order() {
    // Written with the "right" branch first: urdfdom (and so Pinocchio) visits siblings by joint name.
    let text = robot(
        "tree",
        &[
            r#"<link name="base"/>"#.to_string(),
            link("torso", 5.0, "0 0 0.1", "0 0 0", I1),
            link("r1", 1.0, "0 0 0", "0 0 0", I2),
            link("r2", 1.0, "0 0 0", "0 0 0", I2),
            link("l1", 1.0, "0 0 0", "0 0 0", I2),
            link("l2", 1.0, "0 0 0", "0 0 0", I2),
            link("head", 1.0, "0 0 0", "0 0 0", I2),
            joint("right_1", "revolute", "torso", "r1", "0 -0.2 0", "0 0 0", "0 0 1"),
            joint("right_2", "revolute", "r1", "r2", "0.3 0 0", "0 0 0", "0 1 0"),
            joint("left_1", "revolute", "torso", "l1", "0 0.2 0", "0 0 0", "0 0 1"),
            joint("left_2", "revolute", "l1", "l2", "0.3 0 0", "0 0 0", "0 1 0"),
            joint("torso_joint", "revolute", "base", "torso", "0 0 0.5", "0 0 0", "0 0 1"),
            joint("head_pan", "revolute", "torso", "head", "0 0 0.4", "0 0 0", "0 0 1"),
        ],
    );
    let m = load(&text);
    assert_eq!(*m.joint_names, vec!["torso_joint", "head_pan", "left_1", "left_2", "right_1", "right_2"]);
    let parents: Vec<Option<usize>> = m.joints.iter().map(|j| j.parent).collect();
    assert_eq!(parents, vec![None, Some(0), Some(0), Some(2), Some(0), Some(4)]);
    for (i, j) in m.joints.iter().enumerate() {
        assert!(j.parent.is_none_or(|p| p < i), "parent of {i} comes after it");
    }
    assert_eq!(m.ancestors_of(5), &[0, 4, 5]);
}

/// Pose composition `(R_a R_b, p_a + R_a p_b)`.
fn compose(a: (Matrix3<f64>, Vector3<f64>), b: (Matrix3<f64>, Vector3<f64>)) -> (Matrix3<f64>, Vector3<f64>) {
    (a.0 * b.0, a.1 + a.0 * b.1)
}

/// Merges rigid bodies given as (mass, COM, inertia about COM) in one frame, by the parallel-axis theorem.
fn merge(bodies: &[(f64, Vector3<f64>, Matrix3<f64>)]) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let m: f64 = bodies.iter().map(|b| b.0).sum();
    let c = bodies.iter().map(|b| b.1 * b.0).sum::<Vector3<f64>>() / m;
    let mut i = Matrix3::zeros();
    for (mi, ci, ii) in bodies {
        let d = ci - c;
        i += ii + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * *mi;
    }
    (m, c, i)
}

fn fmt_i(i: &Matrix3<f64>) -> [f64; 6] {
    [i[(0, 0)], i[(0, 1)], i[(0, 2)], i[(1, 1)], i[(1, 2)], i[(2, 2)]]
}

#[test]
fn fixed_chain_is_merged_and_equals_the_pre_merged_model() {
    // l1 -fixed A-> tool -fixed B-> tip, and l1 -fixed A-> tool -revolute C-> l2.
    let (ra, pa) = ((0.2, -0.4, 0.9), Vector3::new(0.3, 0.1, -0.2));
    let (rb, pb) = ((-0.5, 0.3, 0.1), Vector3::new(0.0, 0.05, 0.12));
    let (rc, pc) = ((0.7, 0.0, -0.6), Vector3::new(0.1, 0.2, 0.3));
    let v = |p: Vector3<f64>| format!("{} {} {}", p.x, p.y, p.z);
    let e = |r: (f64, f64, f64)| format!("{} {} {}", r.0, r.1, r.2);
    let i_tool = [0.004, 0.0005, 0.0, 0.005, -0.0003, 0.006];
    let i_tip = [0.001, 0.0, 0.0001, 0.002, 0.0, 0.0015];
    let parts = [
        r#"<link name="base"/>"#.to_string(),
        link("l1", 2.0, "0.1 0 0.05", "0.1 0.2 0.3", I1),
        link("tool", 0.7, "0.02 -0.01 0.03", "0.3 -0.1 0.2", i_tool),
        link("tip", 0.2, "0.0 0.0 0.04", "0 0 0", i_tip),
        link("l2", 1.5, "0.2 0.01 0", "0 0 0", I2),
        joint("j1", "revolute", "base", "l1", "0 0 0.3", "0 0 0", "0 0 1"),
        joint("fix_a", "fixed", "l1", "tool", &v(pa), &e(ra), "1 0 0"),
        joint("fix_b", "fixed", "tool", "tip", &v(pb), &e(rb), "1 0 0"),
        joint("j2", "revolute", "tool", "l2", &v(pc), &e(rc), "0 1 0"),
    ];
    let m = load(&robot("fixed", &parts));
    assert_eq!(*m.joint_names, vec!["j1", "j2"]);
    assert_eq!(m.joints[1].parent, Some(0));

    // Expected body 0, by hand: every link's (mass, COM, inertia about COM) in l1's frame.
    let pose_a = (rpy(ra.0, ra.1, ra.2), pa);
    let pose_ab = compose(pose_a, (rpy(rb.0, rb.1, rb.2), pb));
    let in_l1 = |pose: (Matrix3<f64>, Vector3<f64>), mass: f64, c: Vector3<f64>, r_i: Matrix3<f64>, i: [f64; 6]| {
        let r = pose.0 * r_i;
        (mass, pose.1 + pose.0 * c, r * sym(i) * r.transpose())
    };
    let b_l1 =
        in_l1((Matrix3::identity(), Vector3::zeros()), 2.0, Vector3::new(0.1, 0.0, 0.05), rpy(0.1, 0.2, 0.3), I1);
    let b_tool = in_l1(pose_a, 0.7, Vector3::new(0.02, -0.01, 0.03), rpy(0.3, -0.1, 0.2), i_tool);
    let b_tip = in_l1(pose_ab, 0.2, Vector3::new(0.0, 0.0, 0.04), Matrix3::identity(), i_tip);
    let (mass, com, i_c) = merge(&[b_l1, b_tool, b_tip]);
    assert!((m.joints[0].inertia.mass - 2.9).abs() < 1e-15, "masses add up: {}", m.joints[0].inertia.mass);
    assert_close(&m.joints[0].inertia.to_parameters(), &params(mass, com, i_c), 1e-14, "merged body");

    // j2's placement is composed through the fixed joint.
    let want = compose(pose_a, (rpy(rc.0, rc.1, rc.2), pc));
    let (r2, p2) = m.joints[1].x_tree.pose();
    assert_mat_close(&r2, &want.0, 1e-15, "composed rotation of j2");
    assert_close(p2.as_slice(), want.1.as_slice(), 1e-15, "composed origin of j2");

    // The same robot with l1's inertia merged in advance and j2 hung from l1 directly.
    let i_merged = fmt_i(&i_c);
    let (rr, rp, ry) = rpy_of(&want.0);
    let pre = robot(
        "fixed",
        &[
            r#"<link name="base"/>"#.to_string(),
            link("l1", mass, &v(com), "0 0 0", i_merged),
            link("l2", 1.5, "0.2 0.01 0", "0 0 0", I2),
            joint("j1", "revolute", "base", "l1", "0 0 0.3", "0 0 0", "0 0 1"),
            joint("j2", "revolute", "l1", "l2", &v(want.1), &format!("{rr} {rp} {ry}"), "0 1 0"),
        ],
    );
    let m_pre = load(&pre);
    assert_close(&m.parameters(), &m_pre.parameters(), 1e-14, "merged vs pre-merged parameters");
    let (r2_pre, p2_pre) = m_pre.joints[1].x_tree.pose();
    assert_mat_close(&r2, &r2_pre, 1e-14, "merged vs pre-merged placement");
    assert_close(p2.as_slice(), p2_pre.as_slice(), 1e-15, "merged vs pre-merged origin");
}

/// Roll, pitch, yaw of `R = Rz(y) Ry(p) Rx(r)` (away from pitch = +-pi/2).
fn rpy_of(r: &Matrix3<f64>) -> (f64, f64, f64) {
    (r[(2, 1)].atan2(r[(2, 2)]), (-r[(2, 0)]).asin(), r[(1, 0)].atan2(r[(0, 0)]))
}

#[test]
fn links_fixed_to_the_root_are_dropped_and_placements_compose() {
    let text = robot(
        "rooted",
        &[
            r#"<link name="world"/>"#.to_string(),
            // a link fixed to the root never moves: its inertia is checked (tests/urdf_every_link.rs)
            // but not used
            link("pedestal", 50.0, "0 0 0.2", "0 0 0", I2),
            link("l1", 2.0, "0.1 0 0.05", "0 0 0", I1),
            joint("world_joint", "fixed", "world", "pedestal", "1 2 0", "0 0 0.5", "1 0 0"),
            joint("j1", "revolute", "pedestal", "l1", "0 0 0.3", "0 0 0.25", "0 0 1"),
        ],
    );
    let m = load(&text);
    assert_eq!(m.root_name, "world");
    assert_eq!(*m.joint_names, vec!["j1"]);
    assert_eq!(m.joints[0].parent, None);
    assert_eq!(m.joints[0].inertia.mass, 2.0);
    let (r, p) = m.joints[0].x_tree.pose();
    assert_mat_close(&r, &rpy(0.0, 0.0, 0.75), 1e-15, "rotation through the root-fixed link");
    assert_close(p.as_slice(), &[1.0, 2.0, 0.3], 1e-15, "origin through the root-fixed link");
}

#[test]
fn file_loader_reads_files_and_names_the_path_in_errors() {
    let dir = std::env::temp_dir();
    let ok = dir.join(format!("adaptarm_urdf_loader_{}_ok.urdf", std::process::id()));
    let bad = dir.join(format!("adaptarm_urdf_loader_{}_bad.urdf", std::process::id()));
    std::fs::write(&ok, two_link()).unwrap();
    std::fs::write(&bad, "<robot name=\"x\"><link name=").unwrap();
    let m = model_from_urdf_file(&ok).unwrap();
    assert_eq!(m, load(&two_link()));
    let e = model_from_urdf_file(&bad).unwrap_err();
    assert!(matches!(e, DynamicsError::MalformedUrdf { .. }), "{e:?}");
    assert!(e.to_string().contains(&bad.display().to_string()), "{e}");
    let missing = dir.join("adaptarm_no_such_dir/robot.urdf");
    let e = model_from_urdf_file(&missing).unwrap_err();
    assert!(matches!(e, DynamicsError::Io { ref path, .. } if path == &missing.display().to_string()), "{e:?}");
    assert!(e.to_string().contains("adaptarm_no_such_dir"), "{e}");
    let _ = std::fs::remove_file(ok);
    let _ = std::fs::remove_file(bad);
}

// ---- every documented error ----

#[test]
fn malformed_xml_and_missing_attributes_are_malformed_urdf() {
    for text in [
        "",
        "<robot name=\"r\"><link name=\"a\"></robot>",
        "not xml at all",
        // <mass> without value
        r#"<robot name="r"><link name="a"/><link name="b"><inertial><mass/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
           <joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint></robot>"#,
        // joint without child
        r#"<robot name="r"><link name="a"/><joint name="j" type="revolute"><parent link="a"/></joint></robot>"#,
        // unknown joint type
        r#"<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="screw"><parent link="a"/><child link="b"/></joint></robot>"#,
        // no links at all
        r#"<robot name="r"></robot>"#,
    ] {
        let e = load_err(text);
        assert!(matches!(e, DynamicsError::MalformedUrdf { .. }), "{text}: {e:?}");
        assert!(e.to_string().starts_with("malformed URDF: "), "{e}");
    }
}

#[test]
fn duplicate_names_and_bad_limits_are_malformed_and_named() {
    let dup_link = r#"<robot name="r"><link name="a"/><link name="b"/><link name="b"/>
        <joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint></robot>"#;
    let e = load_err(dup_link);
    assert!(matches!(e, DynamicsError::MalformedUrdf { ref reason } if reason.contains("'b'")), "{e:?}");
    let dup_joint = r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint>
        <joint name="j" type="revolute"><parent link="b"/><child link="c"/></joint></robot>"#;
    let e = load_err(dup_joint);
    assert!(matches!(e, DynamicsError::MalformedUrdf { ref reason } if reason.contains("'j'")), "{e:?}");
    let inverted = r#"<robot name="r"><link name="a"/><link name="b"/>
        <joint name="jl" type="revolute"><parent link="a"/><child link="b"/><limit lower="1" upper="-1" effort="1" velocity="1"/></joint></robot>"#;
    let e = load_err(inverted);
    assert!(matches!(e, DynamicsError::MalformedUrdf { ref reason } if reason.contains("'jl'")), "{e:?}");
    let negative = inverted.replace("lower=\"1\" upper=\"-1\" effort=\"1\"", "lower=\"-1\" upper=\"1\" effort=\"-3\"");
    let e = load_err(&negative);
    assert!(
        matches!(e, DynamicsError::MalformedUrdf { ref reason } if reason.contains("'jl'") && reason.contains("effort")),
        "{e:?}"
    );
}

#[test]
fn unknown_link_names_joint_and_link() {
    let text = r#"<robot name="r"><link name="a"/><link name="b"/>
        <joint name="j1" type="revolute"><parent link="a"/><child link="b"/></joint>
        <joint name="j2" type="revolute"><parent link="b"/><child link="ghost"/></joint></robot>"#;
    let e = load_err(text);
    assert_eq!(e, DynamicsError::UnknownLink { joint: "j2".into(), link: "ghost".into() });
    assert!(e.to_string().contains("'j2'") && e.to_string().contains("'ghost'"), "{e}");
    let e = load_err(&text.replace("<parent link=\"a\"/>", "<parent link=\"nowhere\"/>"));
    assert_eq!(e, DynamicsError::UnknownLink { joint: "j1".into(), link: "nowhere".into() });
}

#[test]
fn two_parents_and_cycles_are_not_a_tree() {
    let two_parents = r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="j1" type="revolute"><parent link="a"/><child link="b"/></joint>
        <joint name="j2" type="revolute"><parent link="a"/><child link="c"/></joint>
        <joint name="j3" type="revolute"><parent link="b"/><child link="c"/></joint></robot>"#;
    let e = load_err(two_parents);
    assert!(matches!(e, DynamicsError::NotATree { .. }), "{e:?}");
    let s = e.to_string();
    assert!(s.contains("'c'") && s.contains("'j2'") && s.contains("'j3'"), "{s}");

    let cycle = r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
        <joint name="j1" type="revolute"><parent link="a"/><child link="b"/></joint>
        <joint name="j2" type="revolute"><parent link="c"/><child link="d"/></joint>
        <joint name="j3" type="revolute"><parent link="d"/><child link="c"/></joint></robot>"#;
    let e = load_err(cycle);
    assert!(matches!(e, DynamicsError::NotATree { .. }), "{e:?}");
    assert!(e.to_string().contains("'c'") && e.to_string().contains("cycle"), "{e}");

    let self_loop = r#"<robot name="r"><link name="a"/>
        <joint name="loop" type="revolute"><parent link="a"/><child link="a"/></joint></robot>"#;
    let e = load_err(self_loop);
    assert!(matches!(e, DynamicsError::NotATree { .. }), "{e:?}");
    assert!(e.to_string().contains("'loop'"), "{e}");
}

#[test]
fn several_roots_are_listed() {
    let text = r#"<robot name="r"><link name="a"/><link name="b"/><link name="stray"/>
        <joint name="j1" type="revolute"><parent link="a"/><child link="b"/></joint></robot>"#;
    let e = load_err(text);
    assert_eq!(e, DynamicsError::SeveralRoots { roots: "a, stray".into() });
    assert!(e.to_string().contains("a, stray"), "{e}");
}

#[test]
fn floating_planar_and_spherical_joints_are_unsupported() {
    for kind in ["floating", "planar", "spherical"] {
        let text = format!(
            r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
            <joint name="ok" type="revolute"><parent link="a"/><child link="b"/></joint>
            <joint name="bad_{kind}" type="{kind}"><parent link="b"/><child link="c"/></joint></robot>"#
        );
        let e = load_err(&text);
        assert_eq!(e, DynamicsError::UnsupportedJoint { joint: format!("bad_{kind}"), kind: kind.into() });
        assert!(e.to_string().contains(&format!("'bad_{kind}'")), "{e}");
    }
}

#[test]
fn zero_or_non_finite_axis_is_bad_axis() {
    for axis in ["0 0 0", "0 nan 1", "inf 0 0"] {
        let text = robot(
            "r",
            &[
                r#"<link name="a"/>"#.to_string(),
                r#"<link name="b"/>"#.to_string(),
                joint("spin", "revolute", "a", "b", "0 0 0", "0 0 0", axis),
            ],
        );
        let e = load_err(&text);
        assert!(matches!(e, DynamicsError::BadAxis { ref joint, .. } if joint == "spin"), "{axis}: {e:?}");
        assert!(e.to_string().contains("'spin'"), "{e}");
    }
    // an axis on a fixed joint is not used and not checked
    let text = robot(
        "r",
        &[
            r#"<link name="a"/><link name="b"/><link name="c"/>"#.to_string(),
            joint("spin", "revolute", "a", "b", "0 0 0", "0 0 0", "0 0 1"),
            joint("weld", "fixed", "b", "c", "0 0 0", "0 0 0", "0 0 0"),
        ],
    );
    assert_eq!(load(&text).dof(), 1);
}

fn one_link(mass: &str, xyz: &str, rpy: &str, i: [&str; 6]) -> String {
    format!(
        r#"<robot name="r"><link name="a"/><link name="arm"><inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{mass}"/>
        <inertia ixx="{}" ixy="{}" ixz="{}" iyy="{}" iyz="{}" izz="{}"/></inertial></link>
        <joint name="j" type="revolute"><origin xyz="0 0 0.1"/><parent link="a"/><child link="arm"/><axis xyz="0 0 1"/></joint></robot>"#,
        i[0], i[1], i[2], i[3], i[4], i[5]
    )
}

const GOOD_I: [&str; 6] = ["0.1", "0", "0", "0.1", "0", "0.1"];

#[test]
fn bad_mass_and_bad_inertia_name_the_link() {
    assert_eq!(load(&one_link("1", "0 0 0", "0 0 0", GOOD_I)).dof(), 1);
    let e = load_err(&one_link("-1", "0 0 0", "0 0 0", GOOD_I));
    assert_eq!(e, DynamicsError::BadMass { link: "arm".into(), mass: -1.0 });
    assert!(e.to_string().contains("'arm'"), "{e}");
    // breaks the triangle inequality
    let e = load_err(&one_link("1", "0 0 0", "0.3 0.2 0.1", ["0.1", "0", "0", "0.1", "0", "0.3"]));
    assert!(
        matches!(e, DynamicsError::BadInertia { ref link, ref reason } if link == "arm" && reason.contains("triangle")),
        "{e:?}"
    );
    // not positive semidefinite
    let e = load_err(&one_link("1", "0 0 0", "0 0 0", ["0.1", "0", "0", "0.1", "0", "-0.1"]));
    assert!(
        matches!(e, DynamicsError::BadInertia { ref link, ref reason } if link == "arm" && reason.contains("semidefinite")),
        "{e:?}"
    );
    assert!(e.to_string().contains("'arm'"), "{e}");
}

#[test]
fn nan_and_infinity_are_not_finite_and_named() {
    let cases: [(String, &str, &str); 6] = [
        (one_link("NaN", "0 0 0", "0 0 0", GOOD_I), "mass", "arm"),
        (one_link("inf", "0 0 0", "0 0 0", GOOD_I), "mass", "arm"),
        (one_link("1", "0 nan 0", "0 0 0", GOOD_I), "inertial origin", "arm"),
        (one_link("1", "0 0 0", "0 0 -inf", GOOD_I), "inertial origin", "arm"),
        (one_link("1", "0 0 0", "0 0 0", ["0.1", "NaN", "0", "0.1", "0", "0.1"]), "inertia", "arm"),
        (
            one_link("1", "0 0 0", "0 0 0", GOOD_I).replace("<origin xyz=\"0 0 0.1\"/>", "<origin xyz=\"0 inf 0.1\"/>"),
            "joint origin",
            "j",
        ),
    ];
    for (text, what_want, name_want) in cases {
        let e = load_err(&text);
        match &e {
            DynamicsError::NotFinite { what, name, value } => {
                assert_eq!((what.as_str(), name.as_str()), (what_want, name_want), "{e}");
                assert!(!value.is_finite(), "{e}");
            }
            other => panic!("expected NotFinite for {what_want}, got {other:?}"),
        }
        assert!(e.to_string().contains(&format!("'{name_want}'")), "{e}");
    }
    let nan_limit = one_link("1", "0 0 0", "0 0 0", GOOD_I).replace(
        "<axis xyz=\"0 0 1\"/>",
        "<axis xyz=\"0 0 1\"/><limit lower=\"nan\" upper=\"1\" effort=\"1\" velocity=\"1\"/>",
    );
    let e = load_err(&nan_limit);
    assert!(matches!(e, DynamicsError::NotFinite { ref name, .. } if name == "j"), "{e:?}");
}

#[test]
fn only_fixed_joints_is_no_joints() {
    let text = r#"<robot name="r"><link name="a"/><link name="b"/>
        <joint name="weld" type="fixed"><parent link="a"/><child link="b"/></joint></robot>"#;
    assert_eq!(load_err(text), DynamicsError::NoJoints);
    assert_eq!(load_err(r#"<robot name="r"><link name="a"/></robot>"#), DynamicsError::NoJoints);
}

// ---- mutated input never panics ----

/// A valid description exercising every feature: tree, fixed chains, all moving kinds, limits, mimic.
fn rich_urdf() -> String {
    robot(
        "rich",
        &[
            r#"<link name="world"/>"#.to_string(),
            link("base", 4.0, "0 0 0.1", "0 0 0", I1),
            link("l1", 2.0, "0.1 0 0.05", "0.1 0.2 0.3", I1),
            link("tool", 0.7, "0.02 -0.01 0.03", "0.3 -0.1 0.2", I2),
            link("l2", 1.5, "0.2 0.01 0", "0 0 0", I2),
            link("f1", 0.1, "0 0.01 0", "0 0 0", I2),
            link("f2", 0.1, "0 -0.01 0", "0 0 0", I2),
            r#"<link name="tip"><visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual></link>"#.to_string(),
            joint("world_joint", "fixed", "world", "base", "0 0 0", "0 0 0", "1 0 0"),
            joint("j1", "revolute", "base", "l1", "0 0 0.3", "0 0 0", "0 0 1"),
            joint("fix", "fixed", "l1", "tool", "0.3 0.1 -0.2", "0.2 -0.4 0.9", "1 0 0"),
            joint("j2", "continuous", "tool", "l2", "0.1 0.2 0.3", "0.7 0 -0.6", "0 1 0"),
            joint("finger1", "prismatic", "l2", "f1", "0 0.02 0", "0 0 0", "0 1 0"),
            r#"<joint name="finger2" type="prismatic"><origin xyz="0 -0.02 0"/><parent link="l2"/><child link="f2"/>
               <axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/><mimic joint="finger1"/></joint>"#
                .to_string(),
            joint("tip_joint", "fixed", "l2", "tip", "0 0 0.1", "0 0 0", "1 0 0"),
        ],
    )
}

#[test]
fn the_fuzzing_seed_is_valid() {
    let m = load(&rich_urdf());
    assert_eq!(*m.joint_names, vec!["j1", "j2", "finger1", "finger2"]);
    assert_eq!(m.joints[0].inertia.mass, 2.7);
}

const NUMBERS: [&str; 14] =
    ["NaN", "nan", "-1", "1e308", "-1e308", "inf", "-inf", "0", "", "1e-320", "abc", "1 2", "0 0 0", "-0"];
const WORDS: [&str; 16] = [
    "floating",
    "planar",
    "spherical",
    "fixed",
    "revolute",
    "continuous",
    "prismatic",
    "world",
    "base",
    "l1",
    "tool",
    "l2",
    "j1",
    "link",
    "joint",
    "robot",
];
const CHARS: [char; 12] = ['<', '>', '"', '/', '=', ' ', '0', '9', '.', '-', 'e', 'x'];

#[derive(Clone, Debug)]
enum Mutation {
    DeleteRange(usize, usize),
    DuplicateRange(usize, usize),
    ReplaceChar(usize, usize),
    ReplaceNumber(usize, usize),
    ReplaceWord(usize, usize),
    ReplaceValue(usize, usize),
    DeleteLine(usize),
    DuplicateLine(usize),
}

/// Mutations that keep the XML well-formed (numbers, words, attribute values) are weighted up, so
/// that most cases get past the XML parser and reach the loader's own checks.
fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        1 => (any::<usize>(), 1usize..40).prop_map(|(a, n)| Mutation::DeleteRange(a, n)),
        1 => (any::<usize>(), 1usize..200).prop_map(|(a, n)| Mutation::DuplicateRange(a, n)),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(a, c)| Mutation::ReplaceChar(a, c)),
        4 => (any::<usize>(), any::<usize>()).prop_map(|(a, c)| Mutation::ReplaceNumber(a, c)),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(a, c)| Mutation::ReplaceWord(a, c)),
        6 => (any::<usize>(), any::<usize>()).prop_map(|(a, c)| Mutation::ReplaceValue(a, c)),
        1 => any::<usize>().prop_map(Mutation::DeleteLine),
        1 => any::<usize>().prop_map(Mutation::DuplicateLine),
    ]
}

/// Spans `[start, end)` of maximal runs of characters satisfying `f`.
fn spans(s: &[char], f: impl Fn(char) -> bool) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < s.len() {
        if f(s[i]) {
            let start = i;
            while i < s.len() && f(s[i]) {
                i += 1;
            }
            out.push((start, i));
        } else {
            i += 1;
        }
    }
    out
}

fn replace_span(s: &mut Vec<char>, spans: &[(usize, usize)], pick: usize, with: &str) {
    if spans.is_empty() {
        return;
    }
    let (a, b) = spans[pick % spans.len()];
    s.splice(a..b, with.chars());
}

fn apply(s: &mut Vec<char>, m: &Mutation) {
    if s.is_empty() {
        return;
    }
    let len = s.len();
    match *m {
        Mutation::DeleteRange(a, n) => {
            let a = a % len;
            s.drain(a..(a + n).min(len));
        }
        Mutation::DuplicateRange(a, n) => {
            let a = a % len;
            let piece: Vec<char> = s[a..(a + n).min(len)].to_vec();
            s.splice(a..a, piece);
        }
        Mutation::ReplaceChar(a, c) => s[a % len] = CHARS[c % CHARS.len()],
        Mutation::ReplaceNumber(a, c) => {
            let mut numbers = spans(s, |ch| ch.is_ascii_digit() || ch == '.' || ch == '-' || ch == 'e');
            numbers.retain(|&(x, y)| s[x..y].iter().any(|ch| ch.is_ascii_digit()));
            replace_span(s, &numbers, a, NUMBERS[c % NUMBERS.len()]);
        }
        Mutation::ReplaceValue(a, c) => {
            // the text between a pair of quotes
            let quotes: Vec<usize> = (0..len).filter(|&i| s[i] == '"').collect();
            let values: Vec<(usize, usize)> = quotes.chunks_exact(2).map(|q| (q[0] + 1, q[1])).collect();
            let pool = NUMBERS.len() + WORDS.len();
            let with = match c % pool {
                k if k < NUMBERS.len() => NUMBERS[k],
                k => WORDS[k - NUMBERS.len()],
            };
            replace_span(s, &values, a, with);
        }
        Mutation::ReplaceWord(a, c) => {
            let words = spans(s, |ch| ch.is_ascii_alphanumeric() || ch == '_');
            replace_span(s, &words, a, WORDS[c % WORDS.len()]);
        }
        Mutation::DeleteLine(a) | Mutation::DuplicateLine(a) => {
            let lines: Vec<(usize, usize)> = spans(s, |ch| ch != '\n');
            if lines.is_empty() {
                return;
            }
            let (x, y) = lines[a % lines.len()];
            if matches!(m, Mutation::DeleteLine(_)) {
                s.drain(x..y);
            } else {
                let piece: Vec<char> = s[x..y].to_vec();
                s.splice(y..y, std::iter::once('\n').chain(piece));
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1024))]

    /// Any mutation of a valid description loads or fails with an error, never panics; a model that
    /// loads is a valid tree with finite parameters.
    #[test]
    fn mutated_urdf_never_panics(mutations in proptest::collection::vec(mutation(), 1..5)) {
        let mut text: Vec<char> = rich_urdf().chars().collect();
        for m in &mutations {
            apply(&mut text, m);
        }
        let text: String = text.into_iter().collect();
        match model_from_urdf_str(&text) {
            Ok(model) => {
                prop_assert!(model.dof() > 0);
                for (i, j) in model.joints.iter().enumerate() {
                    prop_assert!(j.parent.is_none_or(|p| p < i));
                    prop_assert!(j.inertia.to_parameters().iter().all(|v| v.is_finite()));
                    prop_assert!((j.axis.norm() - 1.0).abs() < 1e-12);
                    prop_assert!(j.limits.0 <= j.limits.1);
                }
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}
