use faer::c64;
use serde::Serialize;

/// Direction of a mode's orbit relative to the spin (+z).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Whirl {
    /// Orbits turn with the spin (from +x towards +y).
    Forward,
    /// Orbits turn against the spin.
    Backward,
    /// Nodes with a sizeable share of the motion whirl in opposite directions.
    Mixed,
    /// Not rotating: degenerate x/y pairs have no defined whirl.
    None,
}

impl Whirl {
    pub fn as_str(&self) -> &'static str {
        match self {
            Whirl::Forward => "forward",
            Whirl::Backward => "backward",
            Whirl::Mixed => "mixed",
            Whirl::None => "none",
        }
    }
}

/// Share of the orbit-area measure that may whirl the "wrong" way before a mode counts as mixed.
const MIXED_SHARE: f64 = 0.05;

/// Whirl of a mode with eigenvalue λ (Im λ > 0) and displacement eigenvector `shape`
/// (DoF order `[x, y, θx, θy]` per node).
///
/// The node's orbit is q(t) = Re(v e^{iωt}); its signed area rate is ∝ Im(x̄ y): with
/// x = 1, y = −i the orbit is (cos ωt, sin ωt), i.e. turning from +x to +y (forward), and
/// Im(x̄ y) = −1. So forward ⇔ Σ Im(x̄ y) < 0.
pub fn classify(shape: &[c64], spinning: bool) -> Whirl {
    if !spinning {
        return Whirl::None;
    }
    let (mut forward, mut backward) = (0.0, 0.0);
    for node in shape.chunks_exact(4) {
        let (x, y) = (node[0], node[1]);
        let s = x.re * y.im - x.im * y.re; // Im(conj(x) y)
        if s < 0.0 {
            forward -= s;
        } else {
            backward += s;
        }
    }
    let total = forward + backward;
    if total == 0.0 {
        return Whirl::Mixed;
    }
    if forward.min(backward) > MIXED_SHARE * total {
        Whirl::Mixed
    } else if forward > backward {
        Whirl::Forward
    } else {
        Whirl::Backward
    }
}
