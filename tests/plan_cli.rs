//! End-to-end tests of `sicnav plan` on saved synthetic maps.
use sicnav_mapping::mapio::save_map;
use sicnav_mapping::testmaps;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("sicnav_plan_cli_{tag}_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(map: &Path, start: &str, goal: &str, out: &Path, extra: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sicnav"))
        .args(["plan", "--map"])
        .arg(map)
        .args(["--start", start, "--goal", goal, "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn plans_on_a_saved_map_and_writes_json_and_png() {
    let d = tmpdir("ok");
    let yaml = d.join("rooms.yaml");
    save_map(&testmaps::rooms_with_doors(3, 3, 6.0, 1.2, 0.05, 7), &yaml).unwrap();
    let (out, png) = (d.join("path.json"), d.join("path.png"));
    let o = run(
        &yaml,
        "3,3,0",
        "15,15,1.57",
        &out,
        &["--png", png.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let path = doc["path"].as_array().unwrap();
    assert!(path.len() > 50);
    let first: Vec<f64> = path[0]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let last: Vec<f64> = path
        .last()
        .unwrap()
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(first.len(), 3);
    assert!((first[0] - 3.0).abs() < 1e-9 && (first[1] - 3.0).abs() < 1e-9);
    assert!(
        (last[0] - 15.0).abs() < 0.1 && (last[1] - 15.0).abs() < 0.1,
        "{last:?}"
    );
    let length = doc["length"].as_f64().unwrap();
    assert!(length > 16.9 && length < 40.0, "length {length}");
    let segs = doc["segments"].as_array().unwrap();
    assert!(!segs.is_empty());
    assert_eq!(segs[0].as_array().unwrap().len(), 2);
    assert_eq!(segs[0][0].as_array().unwrap().len(), 2);
    // The 0.2 m walls of the 3 x 3 rooms are centre lines (one per straight
    // wall piece between doors), every segment on the walls' cells.
    assert!(segs.len() <= 30, "{} segments", segs.len());
    let grid = testmaps::rooms_with_doors(3, 3, 6.0, 1.2, 0.05, 7);
    let occ = grid.occupied_mask();
    let info = grid.info();
    for s in segs {
        let p: Vec<[f64; 2]> = (0..2)
            .map(|k| [s[k][0].as_f64().unwrap(), s[k][1].as_f64().unwrap()])
            .collect();
        for t in 0..=20 {
            let t = t as f64 / 20.0;
            let q = [
                p[0][0] + t * (p[1][0] - p[0][0]),
                p[0][1] + t * (p[1][1] - p[0][1]),
            ];
            let (ci, cj) = info.cell_of(q);
            let near = (cj - 3..=cj + 3).any(|j| {
                (ci - 3..=ci + 3).any(|i| {
                    info.contains_cell(i, j) && occ[info.index(i as usize, j as usize)] && {
                        let c = info.center(i as usize, j as usize);
                        (c[0] - q[0]).hypot(c[1] - q[1]) <= 0.2
                    }
                })
            });
            assert!(near, "segment {p:?} leaves the walls at {q:?}");
        }
    }
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn bad_inputs_exit_2_and_no_path_exits_3() {
    let d = tmpdir("bad");
    let yaml = d.join("m.yaml");
    let mut b = testmaps::MapBuilder::new(10.0, 10.0, 0.1);
    b.border(0.2)
        .rect(5.0, 0.0, 5.2, 10.0)
        .rect(2.0, 2.0, 3.0, 3.0);
    save_map(&b.build(), &yaml).unwrap();
    let out = d.join("p.json");
    let cases: Vec<(&str, &str, u8, &str)> = vec![
        ("-5,1,0", "4,8,0", 2, "outside the map"),
        ("1,1,0", "2.5,2.5,0", 2, "inside an obstacle"),
        ("1,1", "4,8,0", 2, "x,y,theta"),
        ("1,1,0", "8,8,0", 3, "no path"),
    ];
    for (s, g, code, msg) in cases {
        let o = run(&yaml, s, g, &out, &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(code as i32), "{s} -> {g}: {err}");
        assert!(err.contains(msg), "{s} -> {g}: `{err}` lacks `{msg}`");
    }
    // A wrong YAML.
    let bad = d.join("bad.yaml");
    std::fs::write(&bad, "image: m.pgm\nresolution: -1\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n").unwrap();
    let o = run(&bad, "1,1,0", "4,8,0", &out, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("resolution"));
    let o = run(&d.join("missing.yaml"), "1,1,0", "4,8,0", &out, &[]);
    assert_eq!(o.status.code(), Some(2));
    std::fs::remove_dir_all(&d).ok();
}
