//! DoF order and sign convention — written once, here, and used everywhere.
//!
//! Coordinates: z along the shaft axis (node 0 at z = 0, increasing along the shaft), y vertical
//! (gravity acts along −y), x horizontal, so that (x, y, z) is right-handed.
//!
//! Each node has four lateral DoFs, in this order:
//!
//! | index | DoF | meaning | unit |
//! |---|---|---|---|
//! | 4n + 0 | x  | horizontal translation | m |
//! | 4n + 1 | y  | vertical translation | m |
//! | 4n + 2 | θx | rotation about +x (ROSS `alpha`) | rad |
//! | 4n + 3 | θy | rotation about +y (ROSS `beta`) | rad |
//!
//! Signs (ROSS's): dx/dz = +θy and dy/dz = −θx (small rotations, right-hand rule).
//! The spin Ω is about +z; a forward whirl orbit therefore turns from +x towards +y.
//! Equation of motion: M q̈ + (C + Ω G) q̇ + K q = f, with the disc gyroscopic entry
//! G[θx, θy] = +I_p.

/// Lateral DoFs per node.
pub const DOF_PER_NODE: usize = 4;

/// Offset of each DoF inside a node's block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum Dof {
    X = 0,
    Y = 1,
    ThetaX = 2,
    ThetaY = 3,
}

/// Global index of a DoF at a node.
#[inline]
pub const fn index(node: usize, dof: Dof) -> usize {
    DOF_PER_NODE * node + dof as usize
}

/// Bending planes of a shaft element. In each plane the element is a planar beam with DoFs
/// `[w0, ψ0, w1, ψ1]`, ψ = dw/dz. This maps the element's 8 DoFs
/// `[x0, y0, θx0, θy0, x1, y1, θx1, θy1]` to those of a plane:
/// x–z plane: w = x, ψ = +θy; y–z plane: w = y, ψ = −θx.
pub(crate) const PLANE_XZ: [(usize, f64); 4] = [(0, 1.0), (3, 1.0), (4, 1.0), (7, 1.0)];
pub(crate) const PLANE_YZ: [(usize, f64); 4] = [(1, 1.0), (2, -1.0), (5, 1.0), (6, -1.0)];
