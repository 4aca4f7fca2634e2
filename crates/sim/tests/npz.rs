//! The run file: a hand-written `.npz` that reads back equal, with CRCs right, and that NumPy
//! reads (when python3 with numpy is available).

mod common;

use adaptarm_sim::npz::{crc32, read_npz, run_to_npz};
use adaptarm_sim::save_run;

#[test]
fn crc32_matches_the_standard_check_value() {
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    assert_eq!(crc32(b""), 0);
}

#[test]
fn a_saved_run_reads_back_with_every_array_and_the_metadata() {
    let mut cl = common::kco89_loop();
    cl.settings.decimation = 10;
    let run = cl.run().unwrap();
    let bytes = run_to_npz(&run, Some("name = \"x\"\n")).unwrap();
    let arrays = read_npz(&bytes).unwrap();
    for s in &run.log.series {
        let a = arrays.iter().find(|a| a.name == s.name).unwrap_or_else(|| panic!("{} missing", s.name));
        assert_eq!(a.descr, "<f8");
        assert_eq!(a.shape, s.shape(), "{}", s.name);
        assert_eq!(a.to_f64(), s.data, "{}", s.name);
    }
    let meta = arrays.iter().find(|a| a.name == "metadata").unwrap();
    assert_eq!(meta.descr, "|u1");
    let json: serde_json::Value = serde_json::from_slice(&meta.data).unwrap();
    assert_eq!(json["format"], "adaptarm-run");
    assert_eq!(json["info"]["controller"], "kco89");
    assert!(json["metrics"]["rms_error"].is_array());
    assert!(json["certificate"]["h1_passive"]["held"].as_bool().unwrap());
    let scen = arrays.iter().find(|a| a.name == "scenario").unwrap();
    assert_eq!(scen.data, b"name = \"x\"\n");
    assert_eq!(run.log.get("t").unwrap().shape(), vec![201]);
}

#[test]
fn numpy_reads_the_file() {
    let has_numpy = std::process::Command::new("python3").args(["-c", "import numpy"]).status().map(|s| s.success()).unwrap_or(false);
    if !has_numpy {
        eprintln!("python3 with numpy not found; skipping the numpy check");
        return;
    }
    let run = common::kco89_loop().run().unwrap();
    let dir = std::env::temp_dir().join(format!("adaptarm-npz-{}", std::process::id()));
    let path = dir.join("run.npz");
    save_run(&path, &run, None).unwrap();
    let script = format!(
        "import json, numpy as np\nr = np.load(r'{}')\nm = json.loads(r['metadata'].tobytes())\nprint(r['t'].shape, r['q'].shape, r['theta_hat'].shape, repr(float(r['q'][-1, 0])), m['info']['mode'])",
        path.display()
    );
    let out = std::process::Command::new("python3").args(["-c", &script]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout).trim().to_string();
    let q_end = run.log.get("q").unwrap().last().unwrap()[0];
    assert_eq!(text, format!("(2001,) (2001, 2) (2001, 4) {} continuous", q_end));
    std::fs::remove_dir_all(&dir).ok();
}

