//! The cache's promises, tested through the CLI: reruns are limited to what
//! a change reaches, corruption is detected and rebuilt, a killed run leaves
//! a usable cache, concurrent runs both succeed, and a read-only cache
//! folder is a clear error.

mod common;

use std::time::Duration;

use common::*;

#[test]
fn a_second_run_is_all_cached() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    let first = sb.robodraw(&["run", job.to_str().unwrap(), "--json"]);
    assert_code(&first, 0);
    assert!(
        stage_statuses(&first).iter().all(|(_, s)| s == "ran"),
        "{:?}",
        stage_statuses(&first)
    );
    let second = sb.robodraw(&["run", job.to_str().unwrap(), "--json"]);
    assert_code(&second, 0);
    let statuses = stage_statuses(&second);
    assert!(!statuses.is_empty());
    assert!(statuses.iter().all(|(_, s)| s == "cached"), "{statuses:?}");
    let done = json_lines(&second).pop().unwrap();
    assert_eq!(done["type"], "done");
    assert_eq!(done["ok"], true);
}

#[test]
fn a_changed_rotation_reruns_only_map_and_what_follows() {
    let sb = Sandbox::new();
    let placement = "[placement]\nanchor = { point_mm = [-5, 38, 40] }\nsize_mm = 40\n";
    let job = sb.rabbit_job(placement);
    assert_code(&sb.robodraw(&["run", job.to_str().unwrap()]), 0);
    let job = sb.rabbit_job(&format!("{placement}rotation_deg = 30\n"));
    let plan = sb.robodraw(&["plan", job.to_str().unwrap(), "--json"]);
    let map = json_lines(&plan)
        .into_iter()
        .find(|l| l["stage"] == "map")
        .unwrap();
    assert_eq!(
        map["reason"],
        "job key `placement.rotation_deg` changed from 0.0 to 30.0"
    );
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--json"]);
    assert_code(&out, 0);
    let statuses = stage_statuses(&out);
    let expect = |stage: &str| {
        if ["mesh", "pattern", "segment", "flatten"].contains(&stage) {
            "cached"
        } else {
            "ran"
        }
    };
    assert!(statuses.len() >= 8, "{statuses:?}");
    for (stage, status) in &statuses {
        assert_eq!(status, expect(stage), "{stage}: {statuses:?}");
    }
}

/// Issue 12: `segment` reads the size only through the footprint disc, whose
/// width is `size_mm` rounded up to a √2 ladder (…, 32, 45.25, 64 mm, …):
/// 40 → 44 mm stays on the 45.25 mm rung, so `segment` and `flatten` are
/// cached and only `map` on reruns; 44 → 50 mm crosses to the 64 mm rung.
#[test]
fn a_size_within_one_footprint_rung_keeps_segment_and_flatten_cached() {
    let sb = Sandbox::new();
    let placement = |size: u32| {
        format!("[placement]\nanchor = {{ point_mm = [-5, 38, 40] }}\nsize_mm = {size}\n")
    };
    let job = sb.rabbit_job(&placement(40));
    assert_code(
        &sb.robodraw(&["run", job.to_str().unwrap(), "--until", "map"]),
        0,
    );

    let job = sb.rabbit_job(&placement(44));
    let plan = sb.robodraw(&["plan", job.to_str().unwrap(), "--json"]);
    assert_code(&plan, 0);
    let lines = json_lines(&plan);
    let status = |stage: &str| {
        lines
            .iter()
            .find(|l| l["stage"] == stage)
            .unwrap_or_else(|| panic!("no {stage} in {lines:?}"))
            .clone()
    };
    assert_eq!(status("segment")["status"], "cached", "{lines:?}");
    assert_eq!(status("flatten")["status"], "cached", "{lines:?}");
    assert_eq!(
        status("map")["reason"],
        "job key `placement.size_mm` changed from 40.0 to 44.0"
    );
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--until", "map", "--json"]);
    assert_code(&out, 0);
    let statuses = stage_statuses(&out);
    for (stage, status) in &statuses {
        let expect = if stage == "map" { "ran" } else { "cached" };
        assert_eq!(status, expect, "{stage}: {statuses:?}");
    }

    // The next rung: segment runs again, and says why.
    let job = sb.rabbit_job(&placement(50));
    let plan = sb.robodraw(&["plan", job.to_str().unwrap(), "--json"]);
    let segment = json_lines(&plan)
        .into_iter()
        .find(|l| l["stage"] == "segment")
        .unwrap();
    let reason = segment["reason"].as_str().unwrap_or_default().to_string();
    assert!(
        reason.contains("placement.footprint_width_mm") && reason.contains("to 64.0"),
        "{segment}"
    );
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--until", "map", "--json"]);
    assert_code(&out, 0);
    let statuses = stage_statuses(&out);
    assert!(
        statuses.contains(&("segment".into(), "ran".into())),
        "{statuses:?}"
    );
}

/// The rung's disc is up to √2 times the pattern's, and may merge a
/// neighbouring chart that makes `flatten` split the anchor chart, so that
/// the pattern straddles the split. On the rabbit's head at 65 mm the
/// 90.5 mm rung does that; a disc at 65 mm does not. `map` then segments and
/// flattens with the exact disc and places the pattern (it said "does not
/// fit" before), while 60 mm on the 64 mm rung needs no second try.
#[test]
fn a_size_whose_rung_splits_the_anchor_chart_maps_on_the_exact_disc() {
    let sb = Sandbox::new();
    let placement = |size: u32| {
        format!(
            "[placement]\nanchor = {{ point_mm = [-7.78, -12.88, 82.25] }}\nsize_mm = {size}\nup = [0, 0, 1]\n"
        )
    };
    let fallback = "segmented and flattened again with the disc at placement.size_mm = ";
    for (size, falls_back) in [(60, false), (65, true)] {
        let job = sb.rabbit_job(&placement(size));
        let out = sb.robodraw(&["run", job.to_str().unwrap(), "--until", "map"]);
        assert_code(&out, 0);
        let text = String::from_utf8_lossy(&out.stderr);
        assert_eq!(text.contains(fallback), falls_back, "{size} mm: {text}");
        assert!(text.contains("placed at"), "{size} mm: {text}");
        // The export finds the chart map placed the pattern on (after a
        // fallback, in the exact disc's atlas, which it rebuilds).
        let out_dir = sb.path().join(format!("map-{size}"));
        let out = sb.export(&job, "map", &out_dir, &[]);
        assert_code(&out, 0);
        assert!(out_dir.join("placed.svg").is_file(), "{size} mm");
    }
}

#[test]
fn a_changed_pattern_spacing_reruns_the_pattern_stage_and_what_reads_it() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    assert_code(&sb.robodraw(&["run", job.to_str().unwrap()]), 0);
    let job = sb.rabbit_job("");
    let text = std::fs::read_to_string(&job)
        .unwrap()
        .replace("[pattern]\n", "[pattern]\nspacing_mm = 2.0\n");
    std::fs::write(&job, text).unwrap();
    let plan = sb.robodraw(&["plan", job.to_str().unwrap(), "--json"]);
    assert_code(&plan, 0);
    let lines = json_lines(&plan);
    let pattern = lines.iter().find(|l| l["stage"] == "pattern").unwrap();
    assert_eq!(
        pattern["reason"],
        "job key `pattern.spacing_mm` changed from 1.0 to 2.0"
    );
    let mesh = lines.iter().find(|l| l["stage"] == "mesh").unwrap();
    assert_eq!(mesh["status"], "cached");
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--json"]);
    assert_code(&out, 0);
    let statuses = stage_statuses(&out);
    assert!(
        statuses.contains(&("mesh".into(), "cached".into())),
        "{statuses:?}"
    );
    assert!(
        statuses.contains(&("pattern".into(), "ran".into())),
        "{statuses:?}"
    );
}

#[test]
fn a_flipped_byte_in_a_blob_is_detected_and_rebuilt() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    assert_code(&sb.robodraw(&["run", job.to_str().unwrap()]), 0);
    let blobs = all_files(&sb.cache().join("blobs"));
    assert!(!blobs.is_empty());
    for b in &blobs {
        let mut bytes = std::fs::read(b).unwrap();
        let mid = bytes.len() / 2;
        bytes[mid] ^= 0x01;
        std::fs::write(b, bytes).unwrap();
    }
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--json"]);
    assert_code(&out, 0);
    let err = stderr(&out);
    assert!(err.contains("is corrupt"), "{err}");
    assert!(stage_statuses(&out).iter().all(|(_, s)| s == "ran"));
    assert_code(&sb.robodraw(&["cache", "verify"]), 0);
    let again = sb.robodraw(&["run", job.to_str().unwrap(), "--json"]);
    assert!(stage_statuses(&again).iter().all(|(_, s)| s == "cached"));
}

#[test]
fn cache_verify_reports_corruption_with_exit_1() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    assert_code(&sb.robodraw(&["run", job.to_str().unwrap()]), 0);
    let blob = all_files(&sb.cache().join("blobs")).remove(0);
    std::fs::write(&blob, b"garbage").unwrap();
    let out = sb.robodraw(&["cache", "verify"]);
    assert_code(&out, 1);
    assert!(stderr(&out).contains("corrupt"), "{}", stderr(&out));
    assert_code(&sb.robodraw(&["cache", "verify"]), 0);
}

#[test]
fn a_run_killed_at_any_moment_leaves_a_cache_the_next_run_accepts() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    // Kill runs at increasing delays so some die inside a stage, some while
    // writing, some between stages.
    for delay_ms in [5u64, 15, 30, 50, 80, 120, 200, 350] {
        let _ = std::fs::remove_dir_all(sb.cache());
        let mut child = robodraw_cmd(&sb.cache())
            .args(["run", job.to_str().unwrap()])
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(delay_ms));
        let _ = child.kill(); // SIGKILL on unix
        let _ = child.wait();
        if sb.cache().join("CACHEDIR.TAG").exists() {
            let verify = sb.robodraw(&["cache", "verify"]);
            assert_code(&verify, 0);
        }
        // The next run goes up to `check` only: the kills come within
        // 350 ms, while planning, and stray files are cleared at the start
        // of any run; simulating the whole drawing after each of them
        // would only make the suite slower.
        let out = sb.robodraw(&["run", job.to_str().unwrap(), "--until", "check", "--json"]);
        assert_code(&out, 0);
        // Whatever the killed run was writing is gone after the next run.
        let stray = std::fs::read_dir(sb.cache().join("tmp")).unwrap().count();
        assert_eq!(stray, 0, "files left in tmp/ after a kill at {delay_ms} ms");
    }
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--until", "check", "--json"]);
    assert!(stage_statuses(&out).iter().all(|(_, s)| s == "cached"));
}

#[test]
fn a_temporary_file_of_a_killed_writer_is_removed_by_the_next_run() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    assert_code(&sb.robodraw(&["run", job.to_str().unwrap()]), 0);
    let stray = sb.cache().join("tmp").join("0123abcd.4242.7.tmp");
    std::fs::write(&stray, vec![0u8; 1 << 20]).unwrap();
    assert_code(&sb.robodraw(&["run", job.to_str().unwrap()]), 0);
    assert!(!stray.exists());
}

#[test]
fn two_concurrent_runs_both_succeed_with_valid_entries() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    let spawn = || {
        robodraw_cmd(&sb.cache())
            .args(["run", job.to_str().unwrap(), "--json"])
            .output()
    };
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(spawn);
        let b = s.spawn(spawn);
        (a.join().unwrap().unwrap(), b.join().unwrap().unwrap())
    });
    assert_code(&a, 0);
    assert_code(&b, 0);
    // One computed, the other waited for the lock and found everything cached
    // (or both raced to the lock in some order): either way all entries verify.
    let statuses: Vec<_> = stage_statuses(&a)
        .into_iter()
        .chain(stage_statuses(&b))
        .collect();
    assert!(statuses.iter().any(|(_, s)| s == "cached"), "{statuses:?}");
    assert_code(&sb.robodraw(&["cache", "verify"]), 0);
}

#[cfg(unix)]
#[test]
fn a_read_only_cache_folder_is_a_clear_error() {
    use std::os::unix::fs::PermissionsExt;
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    std::fs::create_dir(sb.cache()).unwrap();
    std::fs::set_permissions(sb.cache(), std::fs::Permissions::from_mode(0o555)).unwrap();
    if std::fs::write(sb.cache().join("probe"), b"").is_ok() {
        eprintln!(
            "skipped: a_read_only_cache_folder_is_a_clear_error: running as root, permissions are not enforced"
        );
        return;
    }
    let out = sb.robodraw(&["run", job.to_str().unwrap()]);
    assert_code(&out, 3);
    let err = stderr(&out);
    assert!(
        err.contains("is not writable") && err.contains("--cache DIR"),
        "{err}"
    );
}

#[test]
fn a_read_only_cache_file_system_is_a_clear_error_even_as_root() {
    // As root, permissions do not stop writes; a cache "folder" that is a
    // file is the portable way to make creating it fail.
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    std::fs::write(sb.cache(), b"not a folder").unwrap();
    let out = sb.robodraw(&["run", job.to_str().unwrap()]);
    assert_code(&out, 3);
    let err = stderr(&out);
    assert!(
        err.contains("is not a folder") && err.contains("--cache DIR"),
        "{err}"
    );
    for cmd in [
        &["cache", "gc"][..],
        &["cache", "verify"],
        &["cache", "clean"],
    ] {
        assert_code(&sb.robodraw(cmd), 3);
    }
}

/// Exit 3 (environment), and nothing written into someone's folder.
#[test]
fn a_folder_that_is_not_a_cache_is_refused_untouched() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    std::fs::create_dir(sb.cache()).unwrap();
    std::fs::write(sb.cache().join("thesis.tex"), b"mine").unwrap();
    let out = sb.robodraw(&["run", job.to_str().unwrap()]);
    assert_code(&out, 3);
    let err = stderr(&out);
    assert!(
        err.contains("is not a robodraw cache") && err.contains("thesis.tex"),
        "{err}"
    );
    assert_eq!(all_files(&sb.cache()).len(), 1, "nothing was written");
    assert!(!sb.cache().join("blobs").exists());
    let gc = sb.robodraw(&["cache", "gc"]);
    assert_code(&gc, 3);
    assert!(
        stderr(&gc).contains("is not a robodraw cache"),
        "{}",
        stderr(&gc)
    );
}

#[test]
fn gc_keeps_every_entry_while_a_run_record_cannot_be_read() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    assert_code(&sb.robodraw(&["run", job.to_str().unwrap()]), 0);
    let records = all_files(&sb.cache().join("runs"));
    assert_eq!(records.len(), 1, "{records:?}");
    std::fs::write(&records[0], b"{ torn").unwrap();
    let manifests = all_files(&sb.cache().join("manifests")).len();
    let blobs = all_files(&sb.cache().join("blobs")).len();
    let out = sb.robodraw(&["cache", "gc"]);
    assert_code(&out, 0);
    let err = stderr(&out);
    assert!(
        err.contains("warning: run record") && err.contains("every entry is kept"),
        "{err}"
    );
    assert_eq!(all_files(&sb.cache().join("manifests")).len(), manifests);
    assert_eq!(all_files(&sb.cache().join("blobs")).len(), blobs);
    let again = sb.robodraw(&["run", job.to_str().unwrap(), "--json"]);
    assert!(stage_statuses(&again).iter().all(|(_, s)| s == "cached"));
}

#[test]
fn export_warns_when_it_rebuilds_a_corrupt_entry() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    assert_code(
        &sb.robodraw(&["run", job.to_str().unwrap(), "--until", "pattern"]),
        0,
    );
    for b in all_files(&sb.cache().join("blobs")) {
        std::fs::write(&b, b"garbage").unwrap();
    }
    let out_dir = sb.path().join("out");
    let out = sb.export(&job, "pattern", &out_dir, &[]);
    assert_code(&out, 0);
    let err = stderr(&out);
    assert!(
        err.contains("warning: cache entry of `pattern` was unusable")
            && err.contains("rebuilding"),
        "{err}"
    );
}

#[test]
fn gc_keeps_the_last_run_and_clean_empties() {
    let sb = Sandbox::new();
    let job = sb.rabbit_job("");
    assert_code(&sb.robodraw(&["run", job.to_str().unwrap()]), 0);
    let text = std::fs::read_to_string(&job)
        .unwrap()
        .replace("[pattern]\n", "[pattern]\nspacing_mm = 2.0\n");
    std::fs::write(&job, text).unwrap();
    assert_code(&sb.robodraw(&["run", job.to_str().unwrap()]), 0);
    let before = all_files(&sb.cache().join("manifests")).len();
    assert_code(&sb.robodraw(&["cache", "gc"]), 0);
    let after = all_files(&sb.cache().join("manifests")).len();
    assert!(
        after < before,
        "gc removed the superseded pattern entry ({before} → {after})"
    );
    let out = sb.robodraw(&["run", job.to_str().unwrap(), "--json"]);
    assert!(
        stage_statuses(&out).iter().all(|(_, s)| s == "cached"),
        "gc kept the live entries"
    );
    assert_code(&sb.robodraw(&["cache", "clean"]), 0);
    assert!(all_files(&sb.cache().join("manifests")).is_empty());
    assert!(sb.cache().join("CACHEDIR.TAG").is_file());
}

fn all_files(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    let Ok(rd) = std::fs::read_dir(dir) else {
        return out;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(all_files(&p));
        } else {
            out.push(p);
        }
    }
    out.sort();
    out
}
