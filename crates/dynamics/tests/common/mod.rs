//! Models and states shared by the dynamics tests.
#![allow(dead_code)]

use adaptarm_dynamics::base_parameters::SplitMix64;
use adaptarm_dynamics::spatial::{rpy, SpatialInertia};
use adaptarm_dynamics::{JointKind, Model};
use nalgebra::{Matrix3, Vector3};

/// A random physically consistent rigid body.
pub fn random_inertia(rng: &mut SplitMix64) -> SpatialInertia {
    let mass = rng.uniform(0.5, 3.0);
    let c = Vector3::new(rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2));
    let principal = Vector3::new(rng.uniform(0.02, 0.1), rng.uniform(0.02, 0.1), rng.uniform(0.02, 0.1));
    let r = rpy(rng.uniform(-3.0, 3.0), rng.uniform(-1.5, 1.5), rng.uniform(-3.0, 3.0));
    // principal moments from a valid box keep the triangle inequality
    let (a, b, cc) = (principal.x, principal.y, principal.z);
    let d = Vector3::new(b + cc, a + cc, a + b);
    SpatialInertia::from_com(mass, c, r * Matrix3::from_diagonal(&d) * r.transpose())
}

/// A random tree: `n` joints, mixed axes (coordinate and general), some prismatic, with branches.
pub fn random_tree(n: usize, seed: u64) -> Model {
    let mut rng = SplitMix64::new(seed);
    let mut m = Model::new("random", "world");
    for i in 0..n {
        let parent = if i == 0 { None } else { Some((rng.next_u64() % i as u64) as usize) };
        let parent = if i > 0 && rng.uniform(0.0, 1.0) < 0.6 { Some(i - 1) } else { parent };
        let axis = match rng.next_u64() % 4 {
            0 => Vector3::x(),
            1 => Vector3::y(),
            2 => Vector3::z(),
            _ => Vector3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)),
        };
        let kind = if rng.uniform(0.0, 1.0) < 0.25 { JointKind::Prismatic } else { JointKind::Revolute };
        let pose = (
            rpy(rng.uniform(-3.0, 3.0), rng.uniform(-1.5, 1.5), rng.uniform(-3.0, 3.0)),
            Vector3::new(rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)),
        );
        let inertia = random_inertia(&mut rng);
        m.add_joint(&format!("j{i}"), &format!("b{i}"), kind, parent, pose, axis, inertia).unwrap();
    }
    m.gravity = Vector3::new(0.3, -0.2, -9.81);
    m
}

/// A random vector of length `n` in `[-s, s]`.
pub fn random_vec(rng: &mut SplitMix64, n: usize, s: f64) -> Vec<f64> {
    (0..n).map(|_| rng.uniform(-s, s)).collect()
}

/// The planar 2R arm of KCO89 as a tree (relative angles, horizontal plane: axes along gravity),
/// link 2's centre of mass off its axis in x and y.
pub fn planar_2r(com2: Vector3<f64>) -> Model {
    let mut m = Model::new("planar2r", "base");
    let id = Matrix3::identity();
    let i1 = SpatialInertia::from_com(1.0, Vector3::new(0.5, 0.0, 0.0), Matrix3::from_diagonal(&Vector3::new(0.01, 0.1, 0.1)));
    let i2 = SpatialInertia::from_com(0.8, com2, Matrix3::from_diagonal(&Vector3::new(0.01, 0.06, 0.06)));
    m.add_joint("shoulder", "link1", JointKind::Revolute, None, (id, Vector3::zeros()), Vector3::z(), i1).unwrap();
    m.add_joint("elbow", "link2", JointKind::Revolute, Some(0), (id, Vector3::new(1.0, 0.0, 0.0)), Vector3::z(), i2).unwrap();
    m
}

