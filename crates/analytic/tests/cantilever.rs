//! Cantilever references: computed βL roots, Euler–Bernoulli curves against their ODE, elastica
//! against linear theory, mode shapes against their ODE, and the FE reference's convergence.
use mpfv_analytic::cantilever::{beta_l_roots, Cantilever, Section};
use mpfv_analytic::fe::{convergence_study, solve_cantilever, BeamMesh};

fn beam(h: f64, section: Section) -> Cantilever {
    Cantilever {
        length: 1.0,
        height: h,
        width: 1.0,
        youngs_modulus: 1.0e6,
        poisson_ratio: 0.3,
        rho0: 1000.0,
        section,
    }
}

#[test]
fn beta_l_roots_match_tabulated_values() {
    let r = beta_l_roots(3);
    for (got, want) in r.iter().zip([1.875104, 4.694091, 7.854757]) {
        assert!((got - want).abs() < 5e-7, "{got} vs {want}");
    }
}

/// w'''' = q/E'I with w(0) = w'(0) = 0, w''(L) = 0 and E'I w'''(L) = −P (tip load) or 0
/// (self-weight), by finite differences of the closed forms.
#[test]
fn euler_bernoulli_curves_solve_the_beam_equation() {
    let b = beam(0.1, Section::PlaneStrain);
    let (p, g) = (3.0, 9.81);
    let ei = b.bending_stiffness();
    let q = b.self_weight_load(g);
    // Central differences are exact for these quartics up to round-off, which grows as d⁻⁴: d = 1e-2.
    let d = 1e-2;
    let d4 = |f: &dyn Fn(f64) -> f64, x: f64| {
        (f(x + 2.0 * d) - 4.0 * f(x + d) + 6.0 * f(x) - 4.0 * f(x - d) + f(x - 2.0 * d)) / d.powi(4)
    };
    let d2 = |f: &dyn Fn(f64) -> f64, x: f64| (f(x + d) - 2.0 * f(x) + f(x - d)) / (d * d);
    let d3 = |f: &dyn Fn(f64) -> f64, x: f64| {
        (f(x + 2.0 * d) - 2.0 * f(x + d) + 2.0 * f(x - d) - f(x - 2.0 * d)) / (2.0 * d.powi(3))
    };
    let wp = |x: f64| b.tip_load_deflection(p, x);
    let wq = |x: f64| b.self_weight_deflection(g, x);
    for x in [0.2, 0.5, 0.8] {
        assert!(d4(&wp, x).abs() < 1e-6 * p / ei);
        assert!((d4(&wq, x) - q / ei).abs() < 1e-4 * q / ei);
    }
    assert_eq!(wp(0.0), 0.0);
    // Clamped slope: the central difference of the cubic is −P d²/(6E'I), not zero.
    assert!(((wp(d) - wp(-d)) / (2.0 * d)).abs() < 1e-3 * p / ei);
    assert!(d2(&wp, 1.0).abs() < 1e-6 * p / ei);
    assert!((d3(&wp, 1.0) * ei + p).abs() < 1e-4 * p, "shear at the tip");
    assert!(d2(&wq, 1.0).abs() < 1e-3 * q / ei && d3(&wq, 1.0).abs() < 1e-3 * q / ei);
    assert!((b.tip_load_tip_deflection(p) - wp(1.0)).abs() < 1e-15);
    assert!((b.self_weight_tip_deflection(g) - wq(1.0)).abs() < 1e-15);
}

#[test]
fn elastica_reduces_to_linear_theory_and_shortens_at_large_load() {
    let b = beam(0.1, Section::PlaneStrain);
    let ei = b.bending_stiffness();
    let p_small = 1e-4 * ei;
    let e = b.elastica(p_small, 0.0, 2000);
    let lin = b.tip_load_tip_deflection(p_small);
    assert!(
        (e.tip_deflection() / lin - 1.0).abs() < 1e-6,
        "{} vs {lin}",
        e.tip_deflection()
    );
    let q_small = 1e-4 * ei;
    let eq = b.elastica(0.0, q_small, 2000);
    let linq = q_small / (8.0 * ei);
    assert!((eq.tip_deflection() / linq - 1.0).abs() < 1e-6);
    // PL²/EI = 1: tabulated elastica tip deflection 0.3017 L (Bisshopp & Drucker 1945), tip x 0.9436 L.
    let big = b.elastica(ei, 0.0, 4000);
    assert!(
        (big.tip_deflection() - 0.3017).abs() < 2e-4,
        "{}",
        big.tip_deflection()
    );
    assert!((big.tip_x() - 0.9436).abs() < 2e-4, "{}", big.tip_x());
}

/// Mode shapes solve φ'''' = β⁴ φ with the clamped–free conditions.
#[test]
fn mode_shapes_solve_the_vibration_equation() {
    let b = beam(0.1, Section::PlaneStrain);
    let roots = beta_l_roots(2);
    for n in 1..=2 {
        let beta = roots[n - 1];
        let f = |x: f64| b.mode_shape(n, x);
        let d = 1e-3;
        let d4 = (f(0.5 + 2.0 * d) - 4.0 * f(0.5 + d) + 6.0 * f(0.5) - 4.0 * f(0.5 - d)
            + f(0.5 - 2.0 * d))
            / d.powi(4);
        assert!((d4 - beta.powi(4) * f(0.5)).abs() < 1e-3 * beta.powi(4) * f(0.5).abs().max(0.1));
        assert!(f(0.0).abs() < 1e-12);
        let d2 = (f(1.0 + d) - 2.0 * f(1.0) + f(1.0 - d)) / (d * d);
        assert!(
            d2.abs() < 1e-4 * beta.powi(2) * f(1.0).abs(),
            "moment-free tip"
        );
    }
    assert!((b.first_mode_velocity(0.5, 1.0) - 0.5).abs() < 1e-15);
}

/// As H/L → 0 the FE tip deflection approaches Euler–Bernoulli + Timoshenko shear: the relative
/// gap falls monotonically and is below 0.5% at H/L = 1/20.
#[test]
fn fe_converges_to_beam_theory_for_slender_beams() {
    let mut gaps = Vec::new();
    for h in [0.2, 0.1, 0.05] {
        let b = beam(h, Section::PlaneStrain);
        let r = solve_cantilever(
            &b,
            BeamMesh {
                nx: (4.0 / h) as usize,
                ny: 4,
            },
            1.0,
            0.0,
            false,
        )
        .unwrap();
        gaps.push((r.tip_deflection / b.timoshenko_tip_load(1.0) - 1.0).abs());
    }
    println!("FE vs Timoshenko relative gap at H/L = 0.2, 0.1, 0.05: {gaps:.3?}");
    assert!(
        gaps[0] > gaps[1] && gaps[1] > gaps[2] && gaps[2] < 5e-3,
        "{gaps:?}"
    );
}

/// L = 1, H = 0.1, E = 1e6, ν = 0.3, plane strain, tip load: the three-level study is in its
/// asymptotic range (monotone, shrinking differences), the finest level is within 0.05% of the
/// Richardson value, which lies within 1% of Timoshenko; the first frequency lies within 2% of
/// Euler–Bernoulli (shear and rotary inertia lower it).
#[test]
fn fe_tip_deflection_is_mesh_converged() {
    let b = beam(0.1, Section::PlaneStrain);
    let s = convergence_study(&b, 2, 1.0, 0.0, true).unwrap();
    let q: Vec<f64> = s.levels.iter().map(|l| l.tip_deflection).collect();
    for l in &s.levels {
        println!(
            "{:?}: {} dofs, tip {:.6e} m, f1 {:.6} Hz",
            l.mesh,
            l.dofs,
            l.tip_deflection,
            l.first_frequency.unwrap()
        );
    }
    println!("observed order {:.3}, extrapolated tip {:.6e} m, f1 {:.6} Hz; Timoshenko {:.6e}, EB f1 {:.6}",
        s.order, s.extrapolated_tip, s.extrapolated_frequency.unwrap(), b.timoshenko_tip_load(1.0), b.natural_frequency(1));
    assert!(q[1] > q[0] && q[2] > q[1] && (q[2] - q[1]) < (q[1] - q[0]));
    assert!(s.order > 1.0 && s.order < 4.5);
    assert!((q[2] / s.extrapolated_tip - 1.0).abs() < 5e-4);
    assert!((s.extrapolated_tip / b.timoshenko_tip_load(1.0) - 1.0).abs() < 1e-2);
    let f = s.extrapolated_frequency.unwrap();
    assert!(f < b.natural_frequency(1) && f > 0.98 * b.natural_frequency(1));
}

/// 3D (H27): a square-section beam converges under refinement, and as it gets slender its tip
/// deflection approaches Timoshenko with the 3D modulus E (gap below 1.5% at L/H = 20).
#[test]
fn fe_3d_converges_to_beam_theory() {
    use mpfv_analytic::fe::{solve_cantilever_3d, BeamMesh3d};
    let mut gaps = Vec::new();
    for (h, n) in [(0.1, 10), (0.05, 20)] {
        let b = Cantilever {
            length: 1.0,
            height: h,
            width: h,
            youngs_modulus: 1.0e6,
            poisson_ratio: 0.3,
            rho0: 1000.0,
            section: Section::ThreeD,
        };
        let coarse = solve_cantilever_3d(
            &b,
            BeamMesh3d {
                nx: n / 2,
                ny: 1,
                nz: 1,
            },
            1.0,
            0.0,
        )
        .unwrap();
        let fine = solve_cantilever_3d(
            &b,
            BeamMesh3d {
                nx: n,
                ny: 2,
                nz: 2,
            },
            1.0,
            0.0,
        )
        .unwrap();
        let timo = b.timoshenko_tip_load(1.0);
        println!("3D H/L = {h}: tip {coarse:.6e} -> {fine:.6e} m, Timoshenko {timo:.6e} m");
        assert!(
            (fine / coarse - 1.0).abs() < 0.02,
            "refinement changes the tip by < 2%"
        );
        gaps.push((fine / timo - 1.0).abs());
    }
    println!("3D FE vs Timoshenko gap: {gaps:.3?}");
    assert!(gaps[1] < gaps[0] && gaps[1] < 1.5e-2, "{gaps:?}");
}

/// The FE displacement at a point: at the tip's mid-node it is the nodal value the tip deflection
/// reads, and along the mid-plane under self-weight it lies between Euler–Bernoulli's curve
/// `q x² (6L² − 4Lx + x²) / (24 E'I)` and Timoshenko's (plus the shear's `q (L x − x²/2) / (κ G A)`;
/// the clamp's restraint of the section keeps FE below it), with the slope at the tip,
/// `q L³ / (6 E'I)` (the shear's is 0 there), within 2%.
#[test]
fn fe_displacement_at_points_follows_the_beam() {
    let b = beam(0.1, Section::PlaneStrain);
    let g = 9.81;
    let mesh = BeamMesh { nx: 40, ny: 4 };
    let r = solve_cantilever(&b, mesh, 0.0, g, false).unwrap();
    let s = 1e-3;
    let at = mpfv_analytic::fe::solve_cantilever_at(
        &b,
        mesh,
        0.0,
        g,
        &[[1.0, 0.0], [0.5, 0.0], [0.75, 0.0], [1.0 - s, 0.0]],
    )
    .unwrap();
    println!("tip {:.6e}, at points {at:?}", r.tip_deflection);
    assert!((at[0] / r.tip_deflection - 1.0).abs() < 1e-13);
    for (k, x) in [(1, 0.5), (2, 0.75)] {
        let q = b.self_weight_load(g);
        let kga = b.shear_coefficient() * b.shear_modulus() * b.area();
        let timo = b.self_weight_deflection(g, x) + q * (x - 0.5 * x * x) / kga;
        let eb = b.self_weight_deflection(g, x);
        assert!(
            eb < at[k] && at[k] < timo,
            "x = {x}: {} vs {eb}, {timo}",
            at[k]
        );
    }
    let slope = (at[0] - at[3]) / s;
    let eb_slope = b.self_weight_load(g) / (6.0 * b.bending_stiffness());
    assert!(
        (slope / eb_slope - 1.0).abs() < 2e-2,
        "{slope} vs {eb_slope}"
    );
}
