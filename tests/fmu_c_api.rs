//! The built FMU library driven through its raw C API, as a host simulator would.

mod common;

use common::{Api, Instance, MANDATORY_FUNCTIONS, OK, vr};

#[test]
fn every_mandatory_function_is_exported_and_nothing_else() {
    let lib = common::library_path();
    let out = std::process::Command::new("nm")
        .args(["-D", "--defined-only"])
        .arg(&lib)
        .output()
        .expect("run nm");
    let text = String::from_utf8_lossy(&out.stdout);
    let mut exported: Vec<&str> = text
        .lines()
        .filter_map(|l| l.split_whitespace().nth(2))
        .collect();
    exported.sort_unstable();
    // The FMI 3.0 set shares the binary (tests/fmi3_robustness.rs drives it): all 75
    // functions of fmi3Functions.h, and nothing else beside the FMI 2.0 ones.
    let (fmi3, exported): (Vec<&str>, Vec<&str>) =
        exported.into_iter().partition(|n| n.starts_with("fmi3"));
    assert_eq!(fmi3.len(), 75, "{fmi3:?}");
    let mut expected = MANDATORY_FUNCTIONS.to_vec();
    expected.sort_unstable();
    assert_eq!(exported, expected);
    assert_eq!(common::version(Api::load()), "2.0");
}

#[test]
fn library_links_nothing_beyond_the_c_runtime() {
    let out = std::process::Command::new("ldd")
        .arg(common::library_path())
        .output()
        .expect("run ldd");
    let text = String::from_utf8_lossy(&out.stdout);
    for line in text.lines() {
        let name = line.split_whitespace().next().unwrap_or("");
        let allowed = [
            "linux-vdso.so",
            "libc.so",
            "libm.so",
            "libgcc_s.so",
            "ld-linux",
            "/lib64/ld-linux",
            // Parts of glibc before 2.34, which the packaged binary is linked against
            // (glibc 2.17, see build-fmu): the C runtime too.
            "libpthread.so",
            "libdl.so",
            "librt.so",
        ];
        assert!(
            allowed.iter().any(|a| name.contains(a)),
            "unexpected dependency: {line}"
        );
    }
}

#[test]
fn default_experiment_through_the_c_api_reproduces_the_paper() {
    let fmu = Instance::new("c_api_default");
    fmu.initialize();
    let h = 1e-3;
    let mut t = 0.0;
    for i in 0..2000 {
        assert_eq!(fmu.do_step(t, h), OK);
        t = (i + 1) as f64 * h;
    }
    // SPEC section 4, case 2; paper values read off plots (~2 %).
    assert!((fmu.real(vr::X_MAX) - 0.70).abs() < 0.014);
    assert!((fmu.real(vr::X_MIN) + 0.11).abs() < 0.0022);
    let (s, lst) = fmu.last_successful_time();
    assert_eq!(s, OK);
    assert!((lst - 2.0).abs() < 1e-12);
    assert_eq!(fmu.terminate(), OK);
}

#[test]
fn results_do_not_depend_on_the_communication_step() {
    let run = |h: f64, name: &str| {
        let fmu = Instance::new(name);
        fmu.initialize();
        let n = (1.0 / h).round() as usize;
        let mut t = 0.0;
        for i in 0..n {
            assert_eq!(fmu.do_step(t, h), OK);
            t = (i + 1) as f64 * h;
        }
        [vr::X, vr::V, vr::X_MAX, vr::X_MIN, vr::E_DISSIPATED].map(|r| fmu.real(r))
    };
    let fine = run(1e-4, "c_api_slicing_fine");
    let coarse = run(0.25, "c_api_slicing_coarse");
    for (a, b) in fine.iter().zip(&coarse) {
        // The integrator's grid does not depend on the communication grid; only the
        // dense-output interpolation differs (4th order, well below 1e-8).
        assert!(
            (a - b).abs() < 1e-8 * (1.0 + a.abs()),
            "{fine:?} vs {coarse:?}"
        );
    }
}
