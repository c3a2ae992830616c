//! Test images drawn by code: membranes as Gaussian lines along polylines (µm),
//! optional rotation and seeded noise. Independent of the renderer.
#![allow(dead_code)]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rouleau::raster::Gray;
use std::f64::consts::PI;

/// A picture: polylines in µm, drawn at `pixel_um` on `w` x `h` pixels.
pub struct Scene {
    pub lines: Vec<Vec<[f64; 2]>>,
}

fn seg_dist(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

impl Scene {
    /// Rotate by `theta` about `c` and shift by `t` (µm).
    pub fn placed(mut self, theta: f64, c: [f64; 2], t: [f64; 2]) -> Self {
        let (s, co) = theta.sin_cos();
        for l in &mut self.lines {
            for p in l.iter_mut() {
                let (x, y) = (p[0] - c[0], p[1] - c[1]);
                *p = [c[0] + t[0] + co * x - s * y, c[1] + t[1] + s * x + co * y];
            }
        }
        self
    }

    /// Render: peak `amp` over `bg`, line σ `sigma_um`, Gaussian noise `noise` (seeded).
    pub fn render(
        &self,
        w: usize,
        h: usize,
        pixel_um: f64,
        sigma_um: f64,
        noise: f64,
        seed: u64,
    ) -> Gray {
        let mut g = Gray::zeros(w, h);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = Normal::new(0.0, noise.max(1e-12)).unwrap();
        for y in 0..h {
            for x in 0..w {
                let p = [x as f64 * pixel_um, y as f64 * pixel_um];
                let d = self
                    .lines
                    .iter()
                    .flat_map(|l| l.windows(2).map(move |s| seg_dist(p, s[0], s[1])))
                    .fold(f64::INFINITY, f64::min);
                let v = 200.0 + 3000.0 * (-0.5 * (d / sigma_um).powi(2)).exp();
                g.data[y * w + x] = (v + if noise > 0.0 { n.sample(&mut rng) } else { 0.0 }) as f32;
            }
        }
        g
    }
}

/// Interface shape: y(x) for x in [0, d].
pub fn interface_y(class: &str, a: f64, d: f64, x: f64) -> f64 {
    match class {
        "sigmoid" => a * (2.0 * PI * x / d).sin(),
        _ => a * (PI * x / d).sin(),
    }
}

fn sample(f: impl Fn(f64) -> [f64; 2], n: usize) -> Vec<[f64; 2]> {
    (0..=n).map(|i| f(i as f64 / n as f64)).collect()
}

/// A doublet with cell diameter `d` µm and half-thickness `t` µm whose
/// interface (class "sigmoid" or "bulge") has amplitude `a`; junctions at
/// (x0, y0) and (x0 + d, y0) before placement. Far sides are flat-topped
/// (superellipse caps overhanging the junctions), so a bulge is male-female.
pub fn doublet(class: &str, a: f64, d: f64, t: f64, x0: f64, y0: f64) -> Scene {
    let iface = sample(|u| [x0 + u * d, y0 + interface_y(class, a, d, u * d)], 80);
    // Far sides: flat-topped superellipse caps joining the interface at the junctions.
    let cap = |sign: f64| {
        sample(
            move |u| {
                let s = 2.0 * u - 1.0;
                let h = (1.0 - s.abs().powi(6)).max(0.0).powf(1.0 / 6.0);
                let yi = interface_y(class, a, d, u * d);
                // Rims overhang the junctions by 0.6 µm, so junctions are Y-shaped.
                let o = 0.6 * s * h;
                [x0 + u * d + o, y0 + yi * (1.0 - h) + sign * 2.0 * t * h]
            },
            120,
        )
    };
    Scene {
        lines: vec![iface, cap(-1.0), cap(1.0)],
    }
}

/// A lone cell: an ellipse of axes `d` x `2t` centred at (cx, cy).
pub fn lone_cell(d: f64, t: f64, cx: f64, cy: f64) -> Scene {
    Scene {
        lines: vec![sample(
            |u| {
                let a = 2.0 * PI * u;
                [cx + 0.5 * d * a.cos(), cy + t * a.sin()]
            },
            160,
        )],
    }
}

/// A rouleau of `n` cells of thickness `w` µm and diameter `d`, stacked
/// along x from x0; internal interfaces slightly bowed (amplitude `a`).
pub fn rouleau(n: usize, w: f64, d: f64, a: f64, x0: f64, y0: f64) -> Scene {
    let len = n as f64 * w;
    let mut lines = vec![
        vec![[x0, y0 - d / 2.0], [x0 + len, y0 - d / 2.0]],
        vec![[x0, y0 + d / 2.0], [x0 + len, y0 + d / 2.0]],
    ];
    for k in 0..=n {
        let bow = if k == 0 || k == n { 0.0 } else { a };
        let xk = x0 + k as f64 * w;
        lines.push(sample(
            |u| [xk + bow * (PI * u).sin(), y0 - d / 2.0 + u * d],
            60,
        ));
    }
    Scene { lines }
}
