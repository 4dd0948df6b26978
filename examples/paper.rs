//! Prints the paper's published numbers (SPEC section 4) next to the model's.
//! Run: `cargo run --release --example paper`

use qzs_isolator::model::Parameters;
use qzs_isolator::scenarios::{paper_case_1, paper_case_2, run_first_oscillation};
use qzs_isolator::simulation::DEFAULT_TOLERANCE;

fn row(name: &str, paper: f64, model: f64) {
    let rel = (model - paper) / paper.abs();
    println!(
        "| {name:<52} | {paper:>9.4} | {model:>11.5} | {:>+7.2} % |",
        100.0 * rel
    );
}

fn header(title: &str) {
    println!("\n{title}\n");
    println!(
        "| {:<52} | {:>9} | {:>11} | {:>9} |",
        "quantity", "paper", "model", "diff"
    );
    println!("|{:-<54}|{:-<11}|{:-<13}|{:-<11}|", "", "", "", "");
}

fn main() {
    let energy = 2000.0;
    let p1 = paper_case_1();
    let (c1, _) = run_first_oscillation(p1, 2.0, DEFAULT_TOLERANCE).expect("case 1 runs");
    header("Case 1: constant friction, x0 = 0, b0 = 2805.57 N, 2000 J (pictures 3-9)");
    row("lower stop x_max, m (eq. 4)", 0.703, c1.x_max);
    row(
        "hysteresis (x_max - x_min)*b0, J (eq. 8)",
        energy,
        (c1.x_max - c1.x_2) * p1.b0,
    );
    println!(
        "\nupper stop x_2 = {:.4} m ({}), F(x_2) = {:.1} N, dissipated to x_2: {:.1} J",
        c1.x_2,
        if c1.stuck_at_x_2 {
            "stuck there"
        } else {
            "turns back"
        },
        c1.force_at_x_2,
        c1.dissipated
    );

    let p2 = paper_case_2();
    let (c2, sim) = run_first_oscillation(p2, 2.0, DEFAULT_TOLERANCE).expect("case 2 runs");
    let Parameters { h, a, m, g, b0, .. } = p2;
    header(
        "Case 2: variable friction (eq. 9), x0 = 0.045 m, 2000 J (picture 10; the FMU defaults)",
    );
    row(
        "velocity at x = x_star going down, m/s",
        4.12,
        c2.v_at_x_star_down,
    );
    row("lower stop x_max, m", 0.70, c2.x_max);
    row(
        "velocity at x = x_star coming up, m/s",
        -0.74,
        c2.v_at_x_star_up,
    );
    row("velocity at x = 0 coming up, m/s", -1.82, c2.v_at_zero_up);
    row("upper stop x_2 (first x_min), m", -0.11, c2.x_2);
    row("F(x_2) = R(x_2) - m*g, N", -5450.0, c2.force_at_x_2);
    row(
        "ratio |F(x_2)|/(h - a - m*g + b0/2)",
        1.56,
        c2.force_at_x_2.abs() / (h - a - m * g + b0 / 2.0),
    );
    row(
        "share of impact energy dissipated, first oscillation",
        0.88,
        c2.dissipated / energy,
    );
    let s = sim.solver_stats();
    println!(
        "\nsolver: {} accepted steps, {} rejected, {} right-hand-side evaluations, {} events over 2 s",
        s.accepted_steps, s.rejected_steps, s.rhs_evaluations, sim.event_count
    );
}
