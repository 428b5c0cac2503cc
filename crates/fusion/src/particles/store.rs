//! The particle store: velocity particles struct-of-arrays, one vector per attribute.

/// Velocity particles, struct of arrays; index `i` of every vector is one particle.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Particles {
    /// World x, metres.
    pub x: Vec<f32>,
    /// World y, metres.
    pub y: Vec<f32>,
    /// Velocity x, m/s.
    pub vx: Vec<f32>,
    /// Velocity y, m/s.
    pub vy: Vec<f32>,
    /// Weight (a share of its cell's P(occupied, v ≠ 0)).
    pub w: Vec<f32>,
    /// 1 for a particle of *unknown velocity* (§3.3.3) drawn this cycle, its velocity a
    /// uniform guess; 0 once it has been through a measurement update and redrawn.
    /// Velocity estimates leave unknown-velocity particles out: they carry no information
    /// yet, so a new track has its first estimate one cycle after its particles are born
    /// (the thesis: "the algorithm takes two frames to generate the first velocity
    /// estimation").
    pub unknown: Vec<u8>,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Appends one particle.
    pub fn push(&mut self, x: f32, y: f32, vx: f32, vy: f32, w: f32) {
        self.x.push(x);
        self.y.push(y);
        self.vx.push(vx);
        self.vy.push(vy);
        self.w.push(w);
        self.unknown.push(0);
    }
}
