//! Long runs never take the process down: a log that would not fit is refused before the run
//! with its size, the memory available and the decimation that would fit; a streamed log goes to
//! its file in chunks, keeps a bounded part in memory and reads back whole, zip64 records
//! included.

use std::path::Path;

use adaptarm_sim::npz::{read_npz, StreamWriter};
use adaptarm_sim::{run_in_engine, run_scenario, RunLog, Scenario, SimError};

fn kco89() -> Scenario {
    Scenario::from_file(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/kco89.toml")).unwrap()
}

#[test]
fn a_log_that_would_not_fit_is_refused_before_the_run() {
    let s = kco89().with_value("duration", toml::Value::from(1e6)).unwrap();
    let t = std::time::Instant::now();
    let e = run_scenario(&s).unwrap_err();
    assert!(t.elapsed().as_secs_f64() < 5.0, "refused before the run, not after filling memory");
    let m = &e.mistakes()[0];
    assert_eq!(m.path, "output.decimation");
    assert!(m.given.contains("1000000001 rows") && m.given.contains("GB"), "{m}");
    assert!(m.allowed.contains("GB of memory available") && m.allowed.contains("output.decimation >=") && m.allowed.contains("output.stream"), "{m}");
    // the decimation it names fits
    let d: usize = m.allowed.split("output.decimation >= ").nth(1).unwrap().split(',').next().unwrap().parse().unwrap();
    let s = s.with_values(&[("output.decimation", toml::Value::from(d as i64)), ("duration", toml::Value::from(2.0))]).unwrap();
    assert!(run_scenario(&s).is_ok());
}

#[test]
fn an_allocation_that_fails_is_an_error_not_an_abort() {
    let e = RunLog::try_with_layout(&[("q", 1 << 40, false)], 1 << 30).unwrap_err();
    assert!(matches!(e, SimError::OutOfMemory { .. }), "{e}");
    assert!(e.to_string().contains("output.stream"));
}

#[test]
fn a_streamed_log_goes_to_its_file_whole_and_the_run_keeps_a_bounded_part() {
    let dir = std::env::temp_dir().join(format!("adaptarm_stream_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("soak.npz");
    let plain = kco89().with_value("duration", toml::Value::from(20.0)).unwrap();
    let streamed = plain
        .with_values(&[("output.stream", toml::Value::from(true)), ("output.file", toml::Value::from(file.display().to_string())), ("output.keep_rows", toml::Value::from(500))])
        .unwrap();
    // the engine's run in memory (run_scenario would take the lane code, whose sin/cos are not
    // the libm's; a streamed run is the engine's)
    let whole = run_in_engine(&plain).unwrap();
    let run = run_scenario(&streamed).unwrap();
    let info = run.info.streamed.as_ref().unwrap();
    assert_eq!(info.rows, 20001);
    assert!(run.log.len() <= 502 && run.log.len() > 400, "{} rows kept", run.log.len());
    assert_eq!(run.log.t().last(), whole.log.t().last(), "the last row is kept");
    // every array of the file equals the plain run's, bit for bit
    let arrays = read_npz(&std::fs::read(&file).unwrap()).unwrap();
    for s in &whole.log.series {
        let a = arrays.iter().find(|a| a.name == s.name).unwrap_or_else(|| panic!("{} missing", s.name));
        assert_eq!(a.shape, s.shape(), "{}", s.name);
        assert_eq!(a.to_f64(), s.data, "{}", s.name);
    }
    // the kept rows are the file's every k-th
    let k = info.keep_every as usize;
    let q = &whole.log.get("q").unwrap().data;
    assert_eq!(&run.log.get("q").unwrap().data[..2], &q[..2]);
    assert_eq!(&run.log.get("q").unwrap().data[2..4], &q[2 * k..2 * k + 2]);
    assert!(arrays.iter().any(|a| a.name == "metadata"));
    assert!(!dir.join("soak.parts-".to_string() + &std::process::id().to_string()).exists(), "the parts are removed");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn zip64_records_read_back() {
    let dir = std::env::temp_dir().join(format!("adaptarm_zip64_{}", std::process::id()));
    let file = dir.join("z.npz");
    let mut log = RunLog::try_with_layout(&[("t", 1, true), ("q", 3, false)], 10).unwrap();
    for k in 0..10 {
        log.push_value(0, k as f64);
        log.push(1, &[k as f64, -(k as f64), 0.5]);
    }
    let layout = vec![("t".to_string(), 1, true), ("q".to_string(), 3, false)];
    let mut w = StreamWriter::create(&file, &layout).unwrap().with_zip64_from(64);
    w.append(&log).unwrap();
    w.append(&log).unwrap();
    w.finish(b"{}", Some("duration = 1")).unwrap();
    let bytes = std::fs::read(&file).unwrap();
    assert!(bytes.windows(4).any(|w| w == [0x50, 0x4b, 0x06, 0x06]), "a zip64 end record");
    let arrays = read_npz(&bytes).unwrap();
    let q = arrays.iter().find(|a| a.name == "q").unwrap();
    assert_eq!(q.shape, vec![20, 3]);
    assert_eq!(q.to_f64()[3 * 13..3 * 14], [3.0, -3.0, 0.5]);
    std::fs::remove_dir_all(&dir).unwrap();
}
