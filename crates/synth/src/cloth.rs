//! Extended position-based dynamics (XPBD, small-steps form: one constraint
//! pass per substep) on a triangle mesh: stretch constraints on the edges,
//! bending as distance constraints across each interior edge, gravity, air
//! damping, attachment of pinned vertices to kinematic targets (rigid, or a
//! stiff spring with a short leash), long-range tethers against
//! over-stretching, and body collision with friction.

use crate::collide::BodyCollider;
use crate::garment::topology;
use crate::vec3::{dist2, norm, scale, sub};
use serde::{Deserialize, Serialize};

/// Gravity, m/s^2 along y.
pub const GRAVITY: f32 = -9.81;

/// Physical parameters of a cloth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClothParams {
    /// Areal density, kg/m^2.
    pub density: f32,
    /// Stretch compliance, m/N (near 0: inextensible).
    pub stretch_compliance: f32,
    /// Bending compliance, m/N (larger is softer).
    pub bend_compliance: f32,
    /// Air damping, 1/s.
    pub damping: f32,
    /// Friction against the body, fraction of tangential slip removed per contact.
    pub friction: f32,
    /// Collision margin from the body surface, metres.
    pub thickness: f32,
    /// Largest distance of a free vertex from its skinned position (None: unlimited).
    pub skin_tether: Option<f32>,
    /// Largest stretch of the straight-line distance to the nearest attached vertex (e.g. 1.03).
    pub attach_tether: Option<f32>,
    /// Constraint passes per substep (stretch, bending, tethers; collision on the even ones).
    pub iterations: usize,
    /// Compliance (m/N) of the attachment of pinned vertices to their targets:
    /// 0 holds them rigidly on the skinned body; above 0 they are simulated
    /// and pulled back by a zero-length spring, so a waistband gives a little
    /// where the body pulls the cloth hard instead of tearing the edges below it.
    pub attach_compliance: f32,
    /// Largest distance of a compliantly attached vertex from its target, metres.
    pub attach_leash: f32,
}

/// Cloth state and constraints.
#[derive(Debug, Clone)]
pub struct Cloth {
    /// Positions.
    pub x: Vec<[f32; 3]>,
    /// Velocities.
    pub v: Vec<[f32; 3]>,
    /// Vertex masses, kg.
    pub mass: Vec<f32>,
    /// Inverse masses (0 for rigidly attached vertices).
    pub inv_mass: Vec<f32>,
    /// Attached (pinned) vertices.
    pub attached: Vec<bool>,
    /// Stretch constraints and rest lengths.
    pub edges: Vec<[u32; 2]>,
    /// Rest length of each edge.
    pub edge_rest: Vec<f32>,
    bends: Vec<[u32; 2]>,
    bend_rest: Vec<f32>,
    /// Per free vertex: nearest attached vertex and the allowed distance.
    lra: Vec<(u32, f32)>,
    prev: Vec<[f32; 3]>,
    /// Parameters.
    pub params: ClothParams,
}

impl Cloth {
    /// A cloth at rest in the shape `rest` (also the initial positions).
    pub fn new(
        rest: &[[f32; 3]],
        faces: &[[u32; 3]],
        pinned: &[bool],
        params: ClothParams,
    ) -> Self {
        let n = rest.len();
        let mut mass = vec![0.0f32; n];
        for f in faces {
            let a = body::surface::triangle_area(
                rest[f[0] as usize],
                rest[f[1] as usize],
                rest[f[2] as usize],
            );
            for &k in f {
                mass[k as usize] += params.density * a / 3.0;
            }
        }
        let rigid = params.attach_compliance <= 0.0;
        let inv_mass = mass
            .iter()
            .zip(pinned)
            .map(|(&m, &p)| {
                if (p && rigid) || m <= 0.0 {
                    0.0
                } else {
                    1.0 / m
                }
            })
            .collect();
        let edges = topology::edges(faces);
        let edge_rest = edges
            .iter()
            .map(|e| dist2(rest[e[0] as usize], rest[e[1] as usize]).sqrt())
            .collect();
        let bends = topology::bending_pairs(faces);
        let bend_rest = bends
            .iter()
            .map(|e| dist2(rest[e[0] as usize], rest[e[1] as usize]).sqrt())
            .collect();
        let anchors: Vec<u32> = (0..n as u32).filter(|&i| pinned[i as usize]).collect();
        let lra = match params.attach_tether {
            Some(slack) if !anchors.is_empty() => (0..n)
                .map(|i| {
                    let (a, d) = anchors
                        .iter()
                        .map(|&a| (a, dist2(rest[i], rest[a as usize])))
                        .min_by(|p, q| p.1.total_cmp(&q.1).then(p.0.cmp(&q.0)))
                        .unwrap_or((i as u32, 0.0));
                    (a, d.sqrt() * slack)
                })
                .collect(),
            _ => Vec::new(),
        };
        Cloth {
            x: rest.to_vec(),
            v: vec![[0.0; 3]; n],
            mass,
            inv_mass,
            attached: pinned.to_vec(),
            edges,
            edge_rest,
            bends,
            bend_rest,
            lra,
            prev: rest.to_vec(),
            params,
        }
    }

    /// One substep of length `dt`: rigidly attached vertices go to `targets`
    /// (the skinned garment at this instant), compliantly attached ones are
    /// pulled toward them, free ones integrate and are projected onto the
    /// constraints, the tethers and out of `body` (at frame fraction `s`,
    /// previous substep at `s_prev`). `extra_damping` (1/s) is added to the
    /// air damping (used while settling).
    #[allow(clippy::too_many_arguments)]
    pub fn substep(
        &mut self,
        dt: f32,
        targets: &[[f32; 3]],
        body: &BodyCollider,
        s_prev: f32,
        s: f32,
        extra_damping: f32,
    ) {
        let p = self.params;
        let keep = (-(p.damping + extra_damping) * dt).exp();
        self.prev.copy_from_slice(&self.x);
        for (((x, v), &w), &t) in self
            .x
            .iter_mut()
            .zip(&mut self.v)
            .zip(&self.inv_mass)
            .zip(targets)
        {
            if w == 0.0 {
                *x = t;
                continue;
            }
            v[1] += GRAVITY * dt;
            *v = scale(*v, keep);
            for (xk, vk) in x.iter_mut().zip(v.iter()) {
                *xk += vk * dt;
            }
        }
        let a_stretch = p.stretch_compliance / (dt * dt);
        let a_bend = p.bend_compliance / (dt * dt);
        let a_attach = p.attach_compliance / (dt * dt);
        for it in 0..p.iterations.max(1) {
            if a_attach > 0.0 {
                for ((x, &t), (&w, &pin)) in self
                    .x
                    .iter_mut()
                    .zip(targets)
                    .zip(self.inv_mass.iter().zip(&self.attached))
                {
                    if pin && w > 0.0 {
                        let k = w / (w + a_attach);
                        for c in 0..3 {
                            x[c] += (t[c] - x[c]) * k;
                        }
                        clamp_to(x, t, p.attach_leash);
                    }
                }
            }
            if let Some(max) = p.skin_tether {
                for (x, &t) in self.x.iter_mut().zip(targets) {
                    clamp_to(x, t, max);
                }
            }
            // Collisions on every other pass (they cost the most); constraints every pass.
            if it % 2 == 0 {
                body.resolve(
                    &mut self.x,
                    &self.prev,
                    &self.inv_mass,
                    s_prev,
                    s,
                    p.thickness,
                    p.friction,
                );
            }
            for (i, &(a, max)) in self.lra.iter().enumerate() {
                if self.inv_mass[i] > 0.0 && !self.attached[i] {
                    let anchor = self.x[a as usize];
                    clamp_to(&mut self.x[i], anchor, max);
                }
            }
            solve_distances(
                &mut self.x,
                &self.inv_mass,
                &self.edges,
                &self.edge_rest,
                a_stretch,
            );
            solve_distances(
                &mut self.x,
                &self.inv_mass,
                &self.bends,
                &self.bend_rest,
                a_bend,
            );
        }
        let inv_dt = 1.0 / dt;
        for i in 0..self.x.len() {
            self.v[i] = scale(sub(self.x[i], self.prev[i]), inv_dt);
        }
    }

    /// Kinetic plus gravitational potential energy (J), potential measured from y = 0.
    pub fn energy(&self) -> f64 {
        self.x
            .iter()
            .zip(&self.v)
            .zip(&self.mass)
            .map(|((x, v), &m)| {
                let m = m as f64;
                let v2 = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) as f64;
                0.5 * m * v2 - m * GRAVITY as f64 * x[1] as f64
            })
            .sum()
    }

    /// Kinetic energy (J).
    pub fn kinetic_energy(&self) -> f64 {
        self.v
            .iter()
            .zip(&self.mass)
            .map(|(v, &m)| 0.5 * m as f64 * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) as f64)
            .sum()
    }

    /// Relative edge-length strain `|e| / rest - 1` of every edge.
    pub fn strains(&self) -> Vec<f32> {
        self.edges
            .iter()
            .zip(&self.edge_rest)
            .map(|(e, &r)| {
                norm(sub(self.x[e[0] as usize], self.x[e[1] as usize])) / r.max(1e-9) - 1.0
            })
            .collect()
    }
}

/// One Gauss-Seidel XPBD pass over distance constraints (fixed order: deterministic).
fn solve_distances(
    x: &mut [[f32; 3]],
    w: &[f32],
    pairs: &[[u32; 2]],
    rest: &[f32],
    alpha_tilde: f32,
) {
    for (e, &r) in pairs.iter().zip(rest) {
        let (a, b) = (e[0] as usize, e[1] as usize);
        let ws = w[a] + w[b];
        if ws == 0.0 {
            continue;
        }
        let d = sub(x[a], x[b]);
        let len = norm(d);
        if len < 1e-9 {
            continue;
        }
        let c = len - r;
        let dl = -c / (ws + alpha_tilde);
        let g = scale(d, dl / len);
        for k in 0..3 {
            x[a][k] += w[a] * g[k];
            x[b][k] -= w[b] * g[k];
        }
    }
}

/// Moves `x` toward `anchor` so it is at most `max` away.
#[inline]
fn clamp_to(x: &mut [f32; 3], anchor: [f32; 3], max: f32) {
    let d = sub(*x, anchor);
    let l = norm(d);
    if l > max && l > 0.0 {
        let k = max / l;
        *x = [
            anchor[0] + d[0] * k,
            anchor[1] + d[1] * k,
            anchor[2] + d[2] * k,
        ];
    }
}
