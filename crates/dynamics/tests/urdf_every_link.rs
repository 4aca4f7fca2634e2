//! Every `<link>` and `<joint>` of a URDF is checked, moving or not: a NaN or negative mass, a
//! NaN or invalid inertia on the fixed root link or a link fixed to it, a NaN origin or axis on a
//! fixed joint, a NaN limit anywhere are `ModelError`s naming the link or joint, as they are on a
//! moving body.

use adaptarm_dynamics::urdf::model_from_urdf_str_with;
use adaptarm_dynamics::{DynamicsError, InertiaCheck};

/// A root `base_link` (its inertial given), a link `base` fixed to it, two moving links and a
/// tool frame fixed to the last.
fn arm(base_mass: &str, base_inertia: [&str; 6], fixed_origin: &str, fixed_axis: &str, fixed_limit: &str) -> String {
    let inertial = |mass: &str, i: [&str; 6]| {
        format!(
            r#"<inertial><origin xyz="0 0 0.05" rpy="0 0 0"/><mass value="{mass}"/><inertia ixx="{}" ixy="{}" ixz="{}" iyy="{}" iyz="{}" izz="{}"/></inertial>"#,
            i[0], i[1], i[2], i[3], i[4], i[5]
        )
    };
    let good = ["0.01", "0", "0", "0.01", "0", "0.01"];
    format!(
        r#"<robot name="r">
  <link name="world"/>
  <joint name="world_joint" type="fixed"><parent link="world"/><child link="base_link"/><origin xyz="0 0 0"/></joint>
  <link name="base_link">{}</link>
  <joint name="base_link-base_fixed_joint" type="fixed"><parent link="base_link"/><child link="base"/><origin xyz="{fixed_origin}" rpy="0 0 3.14159"/><axis xyz="{fixed_axis}"/>{fixed_limit}</joint>
  <link name="base">{}</link>
  <joint name="shoulder" type="revolute"><parent link="base_link"/><child link="upper"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <link name="upper">{}</link>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="lower"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <link name="lower">{}</link>
  <joint name="tool_joint" type="fixed"><parent link="lower"/><child link="tool"/><origin xyz="0.2 0 0"/></joint>
  <link name="tool"/>
</robot>"#,
        inertial(base_mass, base_inertia),
        inertial("0.5", good),
        inertial("2", good),
        inertial("1", good)
    )
}

const GOOD: [&str; 6] = ["0.01", "0", "0", "0.01", "0", "0.01"];

fn load(text: &str) -> Result<adaptarm_dynamics::Model, DynamicsError> {
    model_from_urdf_str_with(text, InertiaCheck::Physical)
}

#[test]
fn the_valid_arm_loads_and_its_fixed_links_do_not_move() {
    let m = load(&arm("4.0", GOOD, "0 0 0", "1 0 0", "")).unwrap();
    assert_eq!(*m.joint_names, ["shoulder", "elbow"]);
}

#[test]
fn a_bad_mass_on_the_fixed_root_link_is_refused_naming_it() {
    for mass in ["nan", "NaN", "inf"] {
        let e = load(&arm(mass, GOOD, "0 0 0", "1 0 0", "")).unwrap_err();
        assert!(matches!(&e, DynamicsError::NotFinite { what, name, .. } if what == "mass" && name == "base_link"), "{mass}: {e:?}");
        assert!(e.to_string().contains("'base_link'"), "{e}");
    }
    let e = load(&arm("-1", GOOD, "0 0 0", "1 0 0", "")).unwrap_err();
    assert_eq!(e, DynamicsError::BadMass { link: "base_link".into(), mass: -1.0 });
}

#[test]
fn a_bad_inertia_on_the_fixed_root_link_is_refused_as_the_check_says() {
    let e = load(&arm("4", ["nan", "0", "0", "0.01", "0", "0.01"], "0 0 0", "1 0 0", "")).unwrap_err();
    assert!(matches!(&e, DynamicsError::NotFinite { what, name, .. } if what == "inertia" && name == "base_link"), "{e:?}");
    // not positive semidefinite: refused under either check
    let not_psd = ["0.01", "0", "0", "0.01", "0", "-0.01"];
    for check in [InertiaCheck::Physical, InertiaCheck::Semidefinite] {
        let e = model_from_urdf_str_with(&arm("4", not_psd, "0 0 0", "1 0 0", ""), check).unwrap_err();
        assert!(matches!(&e, DynamicsError::BadInertia { link, reason } if link == "base_link" && reason.contains("semidefinite")), "{e:?}");
    }
    // breaks the triangle inequality: refused by default, loaded semidefinite
    let thin = ["1", "0", "0", "0", "0", "0"];
    let e = load(&arm("4", thin, "0 0 0", "1 0 0", "")).unwrap_err();
    assert!(matches!(&e, DynamicsError::BadInertia { link, reason } if link == "base_link" && reason.contains("triangle")), "{e:?}");
    assert!(model_from_urdf_str_with(&arm("4", thin, "0 0 0", "1 0 0", ""), InertiaCheck::Semidefinite).is_ok());
}

#[test]
fn a_bad_link_fixed_to_the_root_is_refused_naming_it() {
    let text = arm("4", GOOD, "0 0 0", "1 0 0", "").replacen(r#"<mass value="0.5"/>"#, r#"<mass value="-0.5"/>"#, 1);
    assert_eq!(load(&text).unwrap_err(), DynamicsError::BadMass { link: "base".into(), mass: -0.5 });
}

#[test]
fn a_bad_number_on_a_fixed_joint_is_refused_naming_it() {
    let e = load(&arm("4", GOOD, "0 nan 0", "1 0 0", "")).unwrap_err();
    assert!(matches!(&e, DynamicsError::NotFinite { what, name, .. } if what == "joint origin" && name == "base_link-base_fixed_joint"), "{e:?}");
    let e = load(&arm("4", GOOD, "0 0 0", "0 nan 1", "")).unwrap_err();
    assert!(matches!(&e, DynamicsError::BadAxis { joint, .. } if joint == "base_link-base_fixed_joint"), "{e:?}");
    let e = load(&arm("4", GOOD, "0 0 0", "1 0 0", r#"<limit lower="0" upper="nan" effort="1" velocity="1"/>"#)).unwrap_err();
    assert!(matches!(&e, DynamicsError::NotFinite { what, name, .. } if what == "upper position limit" && name == "base_link-base_fixed_joint"), "{e:?}");
    // the NaN origin of the joint that fixes the root to the world
    let text = arm("4", GOOD, "0 0 0", "1 0 0", "").replace(r#"<child link="base_link"/><origin xyz="0 0 0"/>"#, r#"<child link="base_link"/><origin xyz="nan 0 0"/>"#);
    let e = load(&text).unwrap_err();
    assert!(matches!(&e, DynamicsError::NotFinite { name, .. } if name == "world_joint"), "{e:?}");
    // a zero axis on a fixed joint is not used and stays allowed
    assert!(load(&arm("4", GOOD, "0 0 0", "0 0 0", "")).is_ok());
}

#[test]
fn the_ur5_base_link_is_checked() {
    let Some(dir) = adaptarm_testkit::example_robot_data_dir() else { return };
    let text = std::fs::read_to_string(dir.join("ur_description/urdf/ur5_robot.urdf")).unwrap();
    assert!(load(&text).is_ok());
    // base_link's inertial is the first <mass value="4.0"/> of the file
    let nan_mass = text.replacen(r#"<mass value="4.0"/>"#, r#"<mass value="nan"/>"#, 1);
    assert!(matches!(load(&nan_mass).unwrap_err(), DynamicsError::NotFinite { what, name, .. } if what == "mass" && name == "base_link"));
    let negative = text.replacen(r#"<mass value="4.0"/>"#, r#"<mass value="-4.0"/>"#, 1);
    assert_eq!(load(&negative).unwrap_err(), DynamicsError::BadMass { link: "base_link".into(), mass: -4.0 });
}
