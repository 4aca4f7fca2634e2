//! Loading a [`crate::Model`] from URDF (work in progress by the URDF loader author).
