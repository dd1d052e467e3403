//! The animation page in a real browser: headless Chromium loads the page `furuta simulate
//! --animate` writes, steps to given frames through the page's `window.furuta.seek` hook (the
//! `#test=k1,k2,…` address makes the page do so and report into its `#furuta-test` element), and
//! this test checks that the drawn tip is where the CSV and the model's generated positions put
//! it, that the pixel at its reported screen position has the tip's colour in a screenshot, that
//! the canvas is not blank, and that no JavaScript error occurred.
//!
//! Needs Chromium (`/usr/bin/chromium`, Debian package `chromium`; `FURUTA_CHROMIUM` names
//! another binary). Without it the test fails and says how to install it.

use std::path::{Path, PathBuf};
use std::process::Command;

use furuta::models::{Conventional, Modified3Dof};
use furuta::nalgebra::SVector;
use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_furuta");
/// The colour the page draws the tip in.
const TIP: [u8; 3] = [214, 39, 40];

/// The Chromium binary, or a failure saying how to get one.
fn chromium() -> PathBuf {
    if let Some(p) = std::env::var_os("FURUTA_CHROMIUM") {
        return PathBuf::from(p);
    }
    for p in ["/usr/bin/chromium", "/usr/bin/chromium-browser"] {
        if Path::new(p).exists() {
            return PathBuf::from(p);
        }
    }
    panic!(
        "the browser test needs headless Chromium: install it with `apt-get install -y chromium` \
         (Debian) or name a binary in FURUTA_CHROMIUM"
    );
}

/// A fresh directory for one test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("browser-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("the scratch directory is created");
    dir
}

/// Runs Chromium headless on `url` with `extra` flags; returns its standard output.
fn browse(dir: &Path, url: &str, extra: &[&str]) -> String {
    let profile = dir.join(format!("profile-{}", extra.len()));
    let _ = std::fs::remove_dir_all(&profile);
    let out = Command::new(chromium())
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            "--force-device-scale-factor=1",
            "--window-size=1100,640",
            "--virtual-time-budget=3000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(url)
        .output()
        .expect("chromium runs");
    assert!(
        out.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("the DOM is UTF-8")
}

/// The JSON the page wrote into `#furuta-test`, from a dumped DOM.
fn report(dom: &str) -> Value {
    let start = dom
        .find("<pre id=\"furuta-test\">")
        .unwrap_or_else(|| panic!("no #furuta-test element in the DOM:\n{dom}"))
        + "<pre id=\"furuta-test\">".len();
    let end = start + dom[start..].find("</pre>").expect("the element closes");
    let text = dom[start..end]
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&amp;", "&");
    assert!(
        !text.is_empty(),
        "the page reported nothing (did its script fail?):\n{dom}"
    );
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("bad report {text}: {e}"))
}

/// The rows of a CSV, as numbers.
fn rows(csv: &str) -> Vec<Vec<f64>> {
    csv.lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect()
}

/// Simulates `model`, loads its page at `frames`, and checks the tip against `tip(q)`.
fn check_page<const NQ: usize>(
    name: &str,
    model: &str,
    q0: &str,
    qdot0: &str,
    frames: &[usize],
    tip: impl Fn(&SVector<f64, NQ>) -> [f64; 3],
) {
    let dir = scratch(name);
    let csv = dir.join("run.csv");
    let html = dir.join("run.html");
    let sim = Command::new(BIN)
        .args(["simulate", model, "--q0", q0, "--qdot0", qdot0])
        .args(["--dt", "0.005", "--t-end", "3", "--out"])
        .arg(&csv)
        .arg("--animate")
        .arg(&html)
        .output()
        .expect("furuta runs");
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    let rows = rows(&std::fs::read_to_string(&csv).unwrap());
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(
        !page.contains("http://") && !page.contains("https://") && !page.contains(" src="),
        "the page refers to something outside itself"
    );
    let list: Vec<String> = frames.iter().map(usize::to_string).collect();
    let url = format!("file://{}#test={}", html.display(), list.join(","));

    let r = report(&browse(&dir, &url, &["--dump-dom"]));
    assert_eq!(r["errors"], Value::Array(vec![]), "JavaScript errors");
    assert_eq!(r["frames"].as_u64(), Some(rows.len() as u64));
    let (w, h) = (r["width"].as_f64().unwrap(), r["height"].as_f64().unwrap());
    // A blank canvas has no painted pixel; the drawing covers a few thousand.
    assert!(
        r["painted"].as_u64().unwrap() > 1000,
        "blank canvas: {}",
        r["painted"]
    );
    let seeks = r["seeks"].as_array().unwrap();
    assert_eq!(seeks.len(), frames.len());
    for (&k, s) in frames.iter().zip(seeks) {
        assert_eq!(s["frame"].as_u64(), Some(k as u64));
        assert_eq!(s["t"].as_f64(), Some(rows[k][0]), "time of frame {k}");
        let q = SVector::<f64, NQ>::from_column_slice(&rows[k][1..=NQ]);
        let want = tip(&q);
        for (c, x) in want.iter().enumerate() {
            let got = s["world"][c].as_f64().unwrap();
            assert!(
                (got - x).abs() <= 1e-14,
                "frame {k}: tip component {c} drawn at {got}, the model puts it at {x}"
            );
        }
        assert_eq!(
            s["inside"],
            Value::Bool(true),
            "frame {k}: tip off the canvas"
        );
        let (sx, sy) = (
            s["screen"][0].as_f64().unwrap(),
            s["screen"][1].as_f64().unwrap(),
        );
        assert!((0.0..w).contains(&sx) && (0.0..h).contains(&sy));
    }

    // The screenshot shows the last frame sought: the tip's colour is at its screen position.
    let shot = dir.join(format!("{name}.png"));
    browse(&dir, &url, &[&format!("--screenshot={}", shot.display())]);
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&shot).expect("the screenshot was written"),
    ));
    let mut reader = decoder.read_info().expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("a frame");
    let channels = info.color_type.samples();
    let pixel = |x: usize, y: usize| {
        let i = (y * info.width as usize + x) * channels;
        [buf[i], buf[i + 1], buf[i + 2]]
    };
    let last = seeks.last().unwrap();
    let (sx, sy) = (
        last["screen"][0].as_f64().unwrap().round() as usize,
        last["screen"][1].as_f64().unwrap().round() as usize,
    );
    let near = |a: [u8; 3], b: [u8; 3]| a.iter().zip(b).all(|(x, y)| x.abs_diff(y) <= 12);
    assert!(
        near(pixel(sx, sy), TIP),
        "the screenshot {} has {:?} at the tip's screen position ({sx}, {sy}), not the tip's colour",
        shot.display(),
        pixel(sx, sy)
    );
    // Some pixel well away from the tip is not the tip's colour: the page is not one red blot.
    let far = pixel(
        (sx + 300) % info.width as usize,
        (sy + 200) % info.height as usize,
    );
    assert!(!near(far, TIP));
    eprintln!("screenshot: {}", shot.display());
}

#[test]
fn conventional_tip_is_drawn_where_the_model_puts_it() {
    let p = Conventional::default();
    check_page::<4>(
        "conventional",
        "conventional",
        "1,0,0.6,-0.8",
        "0,2,0,0",
        &[0, 137, 420, 600],
        |q| p.positions(q)[1].into(),
    );
}

#[test]
fn spherical_pendulum_tip_is_drawn_where_the_model_puts_it() {
    let p = Modified3Dof::default();
    check_page::<5>(
        "modified-3dof",
        "modified-3dof",
        "1,0,0.6,0,-0.8",
        "0,1.5,0,2,0",
        &[0, 250, 599],
        |q| p.positions(q)[1].into(),
    );
}

/// What the test copy of an equations page reports: each `<math>`'s box, each fraction's
/// numerator and denominator boxes, and the errors seen (the page itself has no script; the
/// test adds this one to its copy).
const MEASURE: &str = r#"<pre id="furuta-test"></pre><script>
const errors = [];
window.addEventListener('error', e => errors.push(String(e.message)));
window.addEventListener('load', () => {
  const box = el => { const r = el.getBoundingClientRect(); return [r.left, r.top, r.width, r.height]; };
  const maths = [...document.querySelectorAll('math')].map(box);
  const fracs = [...document.querySelectorAll('mfrac')].map(f => [box(f.children[0]), box(f.children[1])]);
  const mathml = typeof MathMLElement !== 'undefined' && document.querySelector('math') instanceof MathMLElement;
  document.getElementById('furuta-test').textContent = JSON.stringify({ errors, maths, fracs, mathml });
});
</script>"#;

/// `furuta show MODEL --format html`: the page renders in the browser, every equation has a
/// box, fractions are stacked (numerator above denominator, so MathML is laid out, not shown
/// as text), nothing is loaded from outside, no error occurs; a screenshot is saved.
fn check_equations(name: &str, model: &str) {
    let dir = scratch(&format!("equations-{name}"));
    let out = Command::new(BIN)
        .args(["show", model, "--format", "html"])
        .output()
        .expect("furuta runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let page = String::from_utf8(out.stdout).expect("the page is UTF-8");
    assert!(page.starts_with("<!DOCTYPE html>") && page.contains("<math display=\"block\">"));
    assert!(
        !page.contains("<script") && !page.contains("http://") && !page.contains(" src="),
        "the page has a script or refers to something outside itself"
    );
    let html = dir.join("equations.html");
    std::fs::write(&html, &page).unwrap();
    let probe = dir.join("probe.html");
    std::fs::write(
        &probe,
        page.replace("</body>", &format!("{MEASURE}</body>")),
    )
    .unwrap();

    let r = report(&browse(
        &dir,
        &format!("file://{}", probe.display()),
        &["--dump-dom"],
    ));
    assert_eq!(r["errors"], Value::Array(vec![]), "errors in the page");
    assert_eq!(
        r["mathml"],
        Value::Bool(true),
        "the browser has no MathML elements"
    );
    let maths = r["maths"].as_array().unwrap();
    assert_eq!(maths.len(), page.matches("<math ").count());
    assert!(maths.len() >= 8, "only {} equations", maths.len());
    for (k, m) in maths.iter().enumerate() {
        let (w, h) = (m[2].as_f64().unwrap(), m[3].as_f64().unwrap());
        assert!(w > 20.0 && h > 8.0, "equation {k} has a box of {w} × {h}");
    }
    let fracs = r["fracs"].as_array().unwrap();
    assert!(!fracs.is_empty(), "no fraction on the page");
    for f in fracs {
        let (num, den) = (&f[0], &f[1]);
        let num_bottom = num[1].as_f64().unwrap() + num[3].as_f64().unwrap();
        let den_top = den[1].as_f64().unwrap();
        assert!(
            num_bottom <= den_top + 0.5,
            "a fraction is not stacked: {f}"
        );
    }
    let shot = dir.join("equations.png");
    browse(
        &dir,
        &format!("file://{}", html.display()),
        &[&format!("--screenshot={}", shot.display())],
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(&shot).expect("the screenshot was written"),
    ));
    let mut reader = decoder.read_info().expect("a PNG");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("a frame");
    // Not blank: dark text on the light background.
    let channels = info.color_type.samples();
    let dark = buf[..info.buffer_size()]
        .chunks(channels)
        .filter(|p| p[..3].iter().all(|&c| c < 100))
        .count();
    assert!(
        dark > 2000,
        "the screenshot is nearly blank ({dark} dark pixels)"
    );
    eprintln!("screenshot: {}", shot.display());
}

#[test]
fn equations_page_renders_its_mathml() {
    check_equations("conventional", "conventional");
}

#[test]
fn equations_page_of_a_model_file_renders_its_mathml() {
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models/lab.rs");
    check_equations("lab-file", file.to_str().unwrap());
}
