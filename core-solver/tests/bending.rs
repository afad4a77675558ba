//! Cantilever under a parabolic end shear: the exact plane elasticity solution of Timoshenko &
//! Goodier (Theory of Elasticity, 3rd ed., art. 21), in the form of Augarde & Deeks (2008,
//! Finite Elem. Anal. Des. 44:595), with plane strain moduli E' = E/(1-nu^2), nu' = nu/(1-nu).
//! Clamped end x = 0 gets the exact displacements, the end x = L the exact shear traction, so the
//! finite-element solution converges to this field.

mod common;

use core_solver::box_mesh::{box_mesh, BoxSpec};
use core_solver::dofs::Constraints;
use core_solver::kinematics::jacobian;
use core_solver::linear::LinearSystem;
use core_solver::loads::add_traction;
use core_solver::material::LinearElastic;
use core_solver::mesh::Mesh;
use core_solver::shape::ElementKind;

struct Cantilever {
    length: f64,
    depth: f64,
    load: f64,
    material: LinearElastic,
}

impl Cantilever {
    fn plane_stress_equivalent(&self) -> (f64, f64) {
        let nu = self.material.nu;
        (self.material.e / (1.0 - nu * nu), nu / (1.0 - nu))
    }

    /// Exact displacement at (x, y), y measured from the bottom of the beam.
    fn displacement(&self, x: f64, y_bottom: f64) -> [f64; 2] {
        let (e, nu) = self.plane_stress_equivalent();
        let (l, d, p) = (self.length, self.depth, self.load);
        let i = d * d * d / 12.0;
        let y = y_bottom - 0.5 * d;
        let ux = -p * y / (6.0 * e * i) * ((6.0 * l - 3.0 * x) * x + (2.0 + nu) * (y * y - d * d / 4.0));
        let uy = p / (6.0 * e * i)
            * (3.0 * nu * y * y * (l - x) + (4.0 + 5.0 * nu) * d * d * x / 4.0 + (3.0 * l - x) * x * x);
        [ux, uy]
    }

    /// Shear stress P/(2I) (D^2/4 - y^2): the traction on the end x = L.
    fn shear(&self, y_bottom: f64) -> f64 {
        let d = self.depth;
        let y = y_bottom - 0.5 * d;
        self.load / (2.0 * d * d * d / 12.0) * (d * d / 4.0 - y * y)
    }

    fn solve(&self, nx: usize, ny: usize) -> (Mesh, Vec<f64>) {
        let mesh = box_mesh(&BoxSpec {
            kind: ElementKind::Quad8,
            size: [self.length, self.depth, 0.0],
            cells: [nx, ny, 0],
            grading: 1.0,
        });
        let mut constraints = Constraints::new(2, mesh.node_count());
        for &n in mesh.node_set("left").expect("box face") {
            let u = self.displacement(0.0, mesh.coords[n][1]);
            constraints.prescribe(n, 0, u[0]).expect("consistent");
            constraints.prescribe(n, 1, u[1]).expect("consistent");
        }
        let mut forces = vec![0.0; 2 * mesh.node_count()];
        let end = mesh.surface("right").expect("box face");
        add_traction(&mesh, &end, |p| [0.0, self.shear(p.x[1]), 0.0], &mut forces);
        let system = LinearSystem::new(&mesh, &self.material, constraints.into_dof_map()).expect("factorizes");
        let u = system.solve(&forces);
        (mesh, u)
    }

    /// L2 norm of the displacement error over the beam (5x5 Gauss points per element, enough
    /// for the quartic integrand of a quadratic-minus-cubic difference on rectangles).
    fn l2_error(&self, mesh: &Mesh, u: &[f64]) -> f64 {
        let g5 = [
            (-0.906_179_845_938_664, 0.236_926_885_056_189),
            (-0.538_469_310_105_683, 0.478_628_670_499_366),
            (0.0, 0.568_888_888_888_889),
            (0.538_469_310_105_683, 0.478_628_670_499_366),
            (0.906_179_845_938_664, 0.236_926_885_056_189),
        ];
        let kind = mesh.kind;
        let (mut n, mut dn) = (vec![0.0; 8], vec![[0.0; 3]; 8]);
        let mut sum = 0.0;
        for e in 0..mesh.element_count() {
            let x = mesh.element_coords(e);
            let nodes = mesh.element(e);
            for &(a, wa) in &g5 {
                for &(b, wb) in &g5 {
                    kind.shape([a, b, 0.0], &mut n, &mut dn);
                    let det = jacobian(2, &x, &dn).determinant();
                    let (mut px, mut uh) = ([0.0; 2], [0.0; 2]);
                    for k in 0..8 {
                        for c in 0..2 {
                            px[c] += n[k] * x[k][c];
                            uh[c] += n[k] * u[2 * nodes[k] + c];
                        }
                    }
                    let ue = self.displacement(px[0], px[1]);
                    sum += wa * wb * det * ((uh[0] - ue[0]).powi(2) + (uh[1] - ue[1]).powi(2));
                }
            }
        }
        sum.sqrt()
    }

    /// FE deflection at the tip on the beam axis (x = L, y = D/2), a node for even ny.
    fn tip_deflection(&self, mesh: &Mesh, u: &[f64]) -> f64 {
        let tip = (0..mesh.node_count())
            .min_by(|&a, &b| {
                let d =
                    |n: usize| (mesh.coords[n][0] - self.length).abs() + (mesh.coords[n][1] - 0.5 * self.depth).abs();
                d(a).total_cmp(&d(b))
            })
            .expect("nodes");
        u[2 * tip + 1]
    }
}

/// Mesh refinement h, h/2, h/4, h/8: quad8 contains complete quadratics, so the L2 displacement
/// error falls as h^3 (e.g. Hughes, The Finite Element Method, 2000, sec. 4.1). The observed
/// order of the two finest pairs must lie in [2.7, 3.3] (the asymptotic range; the band allows
/// pre-asymptotic drift of +-10 %).
#[test]
fn cantilever_converges_at_third_order() {
    let beam = Cantilever { length: 4.0, depth: 1.0, load: 1.0e3, material: LinearElastic { e: 1.0e7, nu: 0.3 } };
    let errors: Vec<f64> = [(4, 1), (8, 2), (16, 4), (32, 8)]
        .iter()
        .map(|&(nx, ny)| {
            let (mesh, u) = beam.solve(nx, ny);
            beam.l2_error(&mesh, &u)
        })
        .collect();
    let orders: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    eprintln!("L2 errors {errors:?}, observed orders {orders:.3?}");
    for &p in &orders[1..] {
        assert!((2.7..=3.3).contains(&p), "observed order {p} (errors {errors:?})");
    }
    let (mesh, u) = beam.solve(32, 8);
    let exact = beam.displacement(beam.length, 0.5 * beam.depth)[1];
    let tip = beam.tip_deflection(&mesh, &u);
    // Converged tip deflection: error ~ h^3 ~ 1e-4 of the value at this mesh.
    assert!(((tip - exact) / exact).abs() < 1e-3, "tip {tip:e} vs exact {exact:e}");
}

/// Nearly incompressible foam (nu = 0.49) on a coarse 10 x 2 mesh of a slender cantilever:
/// quad8 with full integration stays within 2 % of the exact tip deflection (the issue's
/// criterion). Bilinear quads would lock here (shear and volumetric locking).
#[test]
fn nearly_incompressible_cantilever_does_not_lock() {
    let beam = Cantilever { length: 10.0, depth: 1.0, load: 1.0e3, material: LinearElastic { e: 1.0e7, nu: 0.49 } };
    let (mesh, u) = beam.solve(10, 2);
    let exact = beam.displacement(beam.length, 0.5 * beam.depth)[1];
    let tip = beam.tip_deflection(&mesh, &u);
    eprintln!("nu = 0.49: tip {tip:e}, exact {exact:e}, error {:.3e}", (tip - exact) / exact);
    assert!(((tip - exact) / exact).abs() < 0.02, "tip {tip:e} vs exact {exact:e}");
}
