//! `cargo xtask …`: project automation. Set-up of a fresh machine (Python venv with torch for
//! tch), the full test run, the demo, and the checks CI relies on. Dependencies: std and anyhow
//! only; avoid adding more to this crate.

#![allow(clippy::print_stdout, clippy::print_stderr)]

use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, bail};

/// The PyTorch release tch 0.27 is built against.
const TORCH_VERSION: &str = "2.15.0";
/// Crates that must never link libtorch.
const NO_TORCH_CRATES: &[&str] = &[
    "vfnav-core",
    "vfnav-floorplan",
    "vfnav-import",
    "vfnav-sim",
    "vfnav-descriptor",
    "vfnav-cann",
    "vfnav-topo",
    "vfnav-metrics",
    "vfnav-nav",
];
/// Crates that run networks only through the crates that own them: no `tch` among their own
/// (normal) dependencies.
const NO_DIRECT_TORCH_CRATES: &[&str] = &["vfnav-app", "vfnav-eval", "vfnav-nav"];
/// Crates a robot program runs (with their default features) that must not pull in the simulator.
const NO_SIM_CRATES: &[&str] = &[
    "vfnav-core",
    "vfnav-floorplan",
    "vfnav-import",
    "vfnav-descriptor",
    "vfnav-layout",
    "vfnav-cann",
    "vfnav-topo",
    "vfnav-metrics",
    "vfnav-nav",
    "vfnav-models",
    "vfnav-policy",
];
/// The real plan the demo imports.
const DEMO_R2V: &str = "fixtures/plans/r2v/plans/03/b1/679c72ca802a4390dc1b2d60f792/0004.txt";

const HELP: &str = "\
cargo xtask <command>

  setup   install what the project needs on a fresh machine (idempotent): a Python venv in
          .venv with torch==2.15.0 from PyPI, and the .libtorch link that tch builds against
  test    setup, Debian's chromium for the replay page's browser test (apt-get when missing),
          then cargo fmt --check, clippy -D warnings, every test, and the check that the
          libtorch-free crates do not link libtorch
  demo    setup, build the release binary, and run the main job; writes out/demo/
  fixtures [--check]
          train and export the committed models into fixtures/models/ (resumable: rerun
          after an interruption): the descriptor encoders, then the policy. With --check,
          only verify that every committed model and its report are present
  eval [--quick] [--ablations] [--robustness] [--jobs N]
          the standard benchmark: all seven methods on 4 unseen generated houses (62 episodes
          each) and every 30th R2V plan (4 each), vfnav, ddppo-gt, astar and dstar-lite on 4
          generated office floors (30 episodes each, start and goal 20 m or more apart, 3
          steps per 0.25 m of geodesic), localization over 800 shortest-path trajectories,
          tables and figures into out/eval/ (resumes; --quick: a small run into
          out/eval-quick/; --jobs N: N runs at a time, default 2, each one's output in
          out/eval/logs/). --ablations: then `vfnav` again without each of the navigator's
          additions to the paper: the watchdog, door crossing, replanning off the path,
          intermediate goals and the check for shut doors (out/eval/<name>-off/).
          --robustness: then `vfnav robustness` on the houses (10 episodes each) and the R2V
          plans (3 each), one factor at a time, into out/eval/robustness/{houses,r2v}/
  fuzz [--runs N]
          setup, then a mutation fuzzer over every reader (plans, scenes, results files, run
          configurations, the R2V, IndoorGML, OSM and ZInD importers, the models folder):
          N runs (default 1,000,000); a panic, a run over 10 s or one holding over 2 GB fails,
          its input kept in out/fuzz/. Not part of `test` (it takes hours)
  help    this text
";

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = root();
    std::env::set_current_dir(&root).with_context(|| format!("entering {}", root.display()))?;
    match args.first().map(String::as_str) {
        Some("setup") => setup(&root),
        Some("test") => test(&root),
        Some("demo") => demo(&root),
        Some("eval") => {
            let flag = |f: &str| args.iter().any(|a| a == f);
            let mut jobs = EVAL_JOBS;
            let mut rest = args[1..].iter();
            while let Some(a) = rest.next() {
                match a.as_str() {
                    "--quick" | "--ablations" | "--robustness" => {}
                    "--jobs" => {
                        jobs = rest
                            .next()
                            .and_then(|s| s.parse::<usize>().ok())
                            .filter(|&n| n >= 1)
                            .with_context(|| format!("--jobs needs a whole number of 1 or more\n\n{HELP}"))?;
                    }
                    _ => bail!("unknown option `{a}` of `cargo xtask eval`\n\n{HELP}"),
                }
            }
            eval(&root, flag("--quick"), flag("--ablations"), flag("--robustness"), jobs)
        }
        Some("fixtures") => fixtures(&root, args.iter().any(|a| a == "--check")),
        Some("fuzz") => {
            let runs = match args.get(1).map(String::as_str) {
                None => 1_000_000,
                Some("--runs") => args
                    .get(2)
                    .and_then(|s| s.parse::<u64>().ok())
                    .with_context(|| format!("--runs needs a whole number\n\n{HELP}"))?,
                Some(a) => bail!("unknown option `{a}` of `cargo xtask fuzz`\n\n{HELP}"),
            };
            fuzz(&root, runs)
        }
        None | Some("help" | "--help" | "-h") => {
            print!("{HELP}");
            Ok(())
        }
        Some(other) => bail!("unknown command `{other}`\n\n{HELP}"),
    }
}

/// The workspace root: the parent of this crate's folder.
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

fn say(msg: &str) {
    eprintln!("xtask: {msg}");
}

/// Runs a command, failing with its command line if it fails.
fn run(cmd: &mut Command) -> anyhow::Result<()> {
    let line = format!("{cmd:?}");
    say(&format!("running {line}"));
    let status = cmd.status().with_context(|| format!("starting {line}"))?;
    if !status.success() {
        bail!("{line} failed ({status})");
    }
    Ok(())
}

fn output(cmd: &mut Command) -> anyhow::Result<String> {
    let line = format!("{cmd:?}");
    let out = cmd.output().with_context(|| format!("starting {line}"))?;
    if !out.status.success() {
        bail!("{line} failed: {}", String::from_utf8_lossy(&out.stderr).trim());
    }
    Ok(String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// Cargo, with the project's venv first on `PATH`: a user who set `LIBTORCH_USE_PYTORCH=1` (tch's
/// other way to find libtorch) without activating the venv gets the venv's torch, not an error
/// from torch-sys's build script that finds no torch in the system Python.
fn cargo() -> Command {
    let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    let venv_bin = root().join(".venv/bin");
    if venv_bin.is_dir() {
        let rest = std::env::var_os("PATH").unwrap_or_default();
        let paths = std::iter::once(venv_bin).chain(std::env::split_paths(&rest));
        if let Ok(path) = std::env::join_paths(paths) {
            cmd.env("PATH", path);
        }
    }
    cmd
}

/// Disk space the torch install needs at its peak: the installed ~5 GB plus the downloaded wheels.
const TORCH_INSTALL_GIB: f64 = 9.0;

/// Free space, in GiB, on the file system holding `path` (from `df`; `None` when `df` cannot tell).
fn free_gib(path: &Path) -> Option<f64> {
    let out = Command::new("df").arg("-Pk").arg(path).output().ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let kib: f64 = text.lines().nth(1)?.split_whitespace().nth(3)?.parse().ok()?;
    Some(kib / (1024.0 * 1024.0))
}

/// Whether `.libtorch` already points at a torch of the right version.
fn libtorch_ready(root: &Path) -> bool {
    std::fs::read_to_string(root.join(".libtorch/version.py"))
        .is_ok_and(|v| v.contains(&format!("__version__ = '{TORCH_VERSION}")))
        && root.join(".libtorch/lib").is_dir()
        && root.join(".libtorch/include").is_dir()
}

fn setup(root: &Path) -> anyhow::Result<()> {
    if libtorch_ready(root) {
        say(&format!("libtorch {TORCH_VERSION} ready in .libtorch"));
        return Ok(());
    }
    let venv = root.join(".venv");
    let python = venv.join("bin/python");
    if !python.exists() {
        let system_python = ["python3", "python"]
            .into_iter()
            .find(|p| Command::new(p).arg("--version").output().is_ok_and(|o| o.status.success()))
            .context("no python3 on PATH: install Python 3.10+ (with venv) first")?;
        run(Command::new(system_python).args(["-m", "venv"]).arg(&venv))?;
    }
    let have = output(Command::new(&python).args(["-c", "import torch; print(torch.__version__)"])).ok();
    if !have.as_deref().is_some_and(|v| v.starts_with(TORCH_VERSION)) {
        say(&format!("installing torch=={TORCH_VERSION} into .venv (about 5 GB, a few minutes)"));
        let free = free_gib(root);
        if let Some(free) = free.filter(|&f| f < TORCH_INSTALL_GIB) {
            say(&format!(
                "warning: {free:.1} GiB free on the disk of {}; installing torch needs about {TORCH_INSTALL_GIB:.0} GiB",
                root.display()
            ));
        }
        // No pip cache: it would keep a second copy of the ~3 GB of wheels, on a disk that may be
        // short of space.
        run(Command::new(&python)
            .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", "--no-cache-dir"])
            .arg(format!("torch=={TORCH_VERSION}")))
        .with_context(|| {
            let free = free_gib(root).map_or_else(|| "unknown".to_string(), |f| format!("{f:.1} GiB"));
            format!(
                "installing torch into .venv failed (free disk space now: {free}; the install needs about \
                 {TORCH_INSTALL_GIB:.0} GiB, including pip's temporary files in $TMPDIR)"
            )
        })?;
    }
    let torch_dir = output(Command::new(&python).args([
        "-c",
        "import os, importlib.util; print(os.path.dirname(importlib.util.find_spec('torch').origin))",
    ]))?;
    let torch_dir = PathBuf::from(torch_dir);
    let target = torch_dir.strip_prefix(root).map(Path::to_path_buf).unwrap_or(torch_dir);
    let link = root.join(".libtorch");
    if link.symlink_metadata().is_ok() {
        std::fs::remove_file(&link).with_context(|| format!("removing stale {}", link.display()))?;
    }
    std::os::unix::fs::symlink(&target, &link)
        .with_context(|| format!("linking {} -> {}", link.display(), target.display()))?;
    if !libtorch_ready(root) {
        bail!(".libtorch -> {} does not hold torch {TORCH_VERSION} with lib/ and include/", target.display());
    }
    say(&format!("libtorch {TORCH_VERSION} ready: .libtorch -> {}", target.display()));
    Ok(())
}

/// Chromium for the replay page's browser test: Debian's `chromium`, installed with apt-get when
/// missing (as root, or through `sudo -n`); nothing to do when `$VFNAV_CHROMIUM` or `chromium`
/// answers.
fn setup_browser() -> anyhow::Result<()> {
    let exe = std::env::var_os("VFNAV_CHROMIUM").unwrap_or_else(|| "chromium".into());
    let answers =
        |exe: &std::ffi::OsStr| Command::new(exe).arg("--version").output().is_ok_and(|o| o.status.success());
    if answers(&exe) {
        say(&format!("{} ready for the browser test", exe.to_string_lossy()));
        return Ok(());
    }
    let root_user = output(Command::new("id").arg("-u")).is_ok_and(|u| u.trim() == "0");
    let apt = |args: &[&str]| -> anyhow::Result<()> {
        let mut cmd = if root_user {
            Command::new("apt-get")
        } else {
            let mut c = Command::new("sudo");
            c.args(["-n", "apt-get"]);
            c
        };
        run(cmd.env("DEBIAN_FRONTEND", "noninteractive").args(args))
    };
    say("installing Debian's chromium for the replay page's browser test (apt-get, a few minutes)");
    if apt(&["install", "-y", "--no-install-recommends", "chromium"]).is_err() {
        apt(&["update"])?;
        apt(&["install", "-y", "--no-install-recommends", "chromium"])?;
    }
    if !answers(std::ffi::OsStr::new("chromium")) {
        bail!(
            "chromium was installed but `chromium --version` fails; set VFNAV_CHROMIUM to a working Chromium"
        );
    }
    Ok(())
}

fn test(root: &Path) -> anyhow::Result<()> {
    setup(root)?;
    setup_browser()?;
    run(cargo().args(["fmt", "--all", "--check"]))?;
    run(cargo().args(["clippy", "--workspace", "--all-targets", "--", "-D", "warnings"]))?;
    run(cargo().args(["test", "--workspace"]))?;
    for krate in NO_TORCH_CRATES {
        let out = cargo().args(["tree", "-p", krate, "-i", "torch-sys", "--edges", "all"]).output()?;
        let stderr = String::from_utf8_lossy(&out.stderr);
        if out.status.success() || !stderr.contains("did not match any packages") {
            bail!(
                "{krate} links libtorch (or cargo tree failed): {}{stderr}",
                String::from_utf8_lossy(&out.stdout)
            );
        }
        say(&format!("{krate} does not link libtorch"));
    }
    for krate in NO_DIRECT_TORCH_CRATES {
        let out = cargo()
            .args(["tree", "-p", krate, "-e", "normal", "--depth", "1", "--prefix", "none"])
            .output()?;
        anyhow::ensure!(
            out.status.success(),
            "cargo tree -p {krate} failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8_lossy(&out.stdout);
        if let Some(line) = text.lines().find(|l| l.starts_with("tch ") || l.starts_with("torch-sys ")) {
            bail!("{krate} depends on libtorch directly ({line}); run networks through vfnav-models");
        }
        say(&format!("{krate} does not depend on libtorch directly"));
    }
    for krate in NO_SIM_CRATES {
        let out = cargo().args(["tree", "-p", krate, "-e", "normal", "-i", "vfnav-sim"]).output()?;
        let text = String::from_utf8_lossy(&out.stdout);
        let stderr = String::from_utf8_lossy(&out.stderr);
        let absent = stderr.contains("did not match any packages") || stderr.contains("nothing to print");
        if !absent || !text.trim().is_empty() {
            bail!("{krate} depends on vfnav-sim (or cargo tree failed): {text}{stderr}");
        }
        say(&format!("{krate} does not depend on the simulator"));
    }
    say("all checks passed");
    Ok(())
}

fn fuzz(root: &Path, runs: u64) -> anyhow::Result<()> {
    setup(root)?;
    run(cargo().args(["build", "--release", "-p", "vfnav-app", "--example", "fuzz"]))?;
    let bin = root.join("target/release/examples/fuzz");
    let r = run(Command::new(&bin).args(["--runs", &runs.to_string()]));
    let current = root.join("out/fuzz/current.bin");
    if r.is_err() && current.is_file() {
        bail!(
            "the fuzzer died on the input kept in {} (an abort: most likely an allocation over the cap)",
            current.display()
        );
    }
    r
}

fn demo(root: &Path) -> anyhow::Result<()> {
    setup(root)?;
    run(cargo().args(["build", "--release", "-p", "vfnav-app"]))?;
    let vfnav = root.join("target/release/vfnav");
    let out = root.join("out/demo");
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let plan = out.join("plan.json");
    run(Command::new(&vfnav).args(["import", "r2v", DEMO_R2V, "--name", "r2v-demo", "--out"]).arg(&plan))?;
    run(Command::new(&vfnav).arg("render-plan").arg(&plan).arg("--out").arg(out.join("plan.png")))?;
    run(Command::new(&vfnav).arg("demo").arg("--plan").arg(&plan).arg("--out").arg(&out))?;
    say(&format!("demo done: {} (trajectory.png, results.json, topo.json)", out.display()));
    Ok(())
}

/// Plans of the standard benchmark: unseen generated houses and a fixed slice of the R2V plans.
const EVAL_HOUSES: usize = 4;
const EVAL_EPISODES_PER_HOUSE: usize = 62;
const EVAL_R2V_EVERY: usize = 30;
const EVAL_EPISODES_PER_R2V: usize = 4;
const LOC_TRAJECTORIES_PER_HOUSE: usize = 200;
/// The buildings set: generated office floors, long episodes with a budget that fits them.
const EVAL_BUILDINGS: usize = 4;
const EVAL_EPISODES_PER_BUILDING: usize = 30;
const BUILDING_ARGS: [&str; 4] = ["--min-geodesic-m", "20", "--max-steps-per-m", "3"];
/// The methods run on the buildings set.
const BUILDING_METHODS: [&str; 4] = ["vfnav", "ddppo-gt", "astar", "dstar-lite"];
/// `vfnav eval --batch` of the benchmark's navigation runs: network calls 4 rows a pass, 13 %
/// less wall time than one at a time here, the same episodes (docs/BENCHMARKS.md).
const EVAL_BATCH: &str = "4";
const METHODS: [&str; 7] = [
    "vfnav",
    "vfnav-wo-topo",
    "vfnav-wo-topo-wo-cann",
    "vfnav-wo-topo-wo-loc",
    "ddppo-gt",
    "astar",
    "dstar-lite",
];

fn r2v_files(dir: &Path, out: &mut Vec<PathBuf>) -> anyhow::Result<()> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            r2v_files(&p, out)?;
        } else if p.extension().is_some_and(|e| e == "txt") {
            out.push(p);
        }
    }
    Ok(())
}

/// The standard benchmark: every method on the unseen houses and the R2V slice, four on the
/// office floors, localization along shortest-path trajectories, the tables and figures. Each
/// step resumes (results already written are kept). `ablations`: afterwards, `vfnav` without
/// each of the navigator's additions to the paper, each into its own folder.
fn eval(root: &Path, quick: bool, ablations: bool, robustness: bool, jobs: usize) -> anyhow::Result<()> {
    setup(root)?;
    run(cargo().args(["build", "--release", "-p", "vfnav-app"]))?;
    let vfnav = root.join("target/release/vfnav");
    let out = root.join(if quick { "out/eval-quick" } else { "out/eval" });
    let houses = out.join("houses");
    let r2v = out.join("r2v");
    let buildings = out.join("buildings");
    std::fs::create_dir_all(&r2v).with_context(|| format!("creating {}", r2v.display()))?;
    let start = std::time::Instant::now();
    run(Command::new(&vfnav)
        .args(["generate-houses", "--count", &EVAL_HOUSES.to_string(), "--seed", "1000000", "--out"])
        .arg(&houses))?;
    run(Command::new(&vfnav)
        .args(["generate-buildings", "--count", &EVAL_BUILDINGS.to_string(), "--seed", "1000000", "--out"])
        .arg(&buildings))?;
    let mut files = Vec::new();
    r2v_files(&root.join("fixtures/plans/r2v/plans"), &mut files)?;
    for (k, f) in files.iter().enumerate().filter(|(k, _)| k % EVAL_R2V_EVERY == 0) {
        let name = format!("r2v-{k:03}");
        let dst = r2v.join(format!("{name}.json"));
        if !dst.is_file() {
            run(Command::new(&vfnav)
                .args(["import", "r2v"])
                .arg(f)
                .args(["--name", &name, "--out"])
                .arg(&dst))?;
        }
    }
    let (per_house, per_r2v, per_building, loc_per) = if quick {
        (4, 1, 1, 8)
    } else {
        (
            EVAL_EPISODES_PER_HOUSE,
            EVAL_EPISODES_PER_R2V,
            EVAL_EPISODES_PER_BUILDING,
            LOC_TRAJECTORIES_PER_HOUSE,
        )
    };
    // The navigation runs into `dir` whose results are not there yet (those are kept).
    let nav = |dir: &Path, m: &str, extra: &[&std::ffi::OsStr]| -> Vec<Run> {
        let sets: [(&str, &PathBuf, usize, &[&str]); 3] = [
            ("houses", &houses, per_house, &[]),
            ("r2v", &r2v, per_r2v, &[]),
            ("buildings", &buildings, per_building, &BUILDING_ARGS),
        ];
        let mut runs = Vec::new();
        for (set, plans, n, set_args) in sets {
            if set == "buildings" && !BUILDING_METHODS.contains(&m) {
                continue;
            }
            let res = dir.join(format!("nav-{set}-{m}.json"));
            if res.is_file() {
                say(&format!("{} exists: kept", res.display()));
                continue;
            }
            let mut cmd = Command::new(&vfnav);
            cmd.args(["eval", "--plans"])
                .arg(plans)
                .args(["--method", m, "--episodes-per-plan", &n.to_string()])
                .args(set_args)
                .args(extra)
                .args(["--batch", EVAL_BATCH, "--seed", "0", "--out"])
                .arg(&res);
            runs.push(Run { name: res, cmd });
        }
        runs
    };
    let mut runs: Vec<Run> = METHODS.iter().flat_map(|m| nav(&out, m, &[])).collect();
    // The three localization methods watch the same trajectories: one pass for those missing
    // (one image descriptor per step for both visual ones).
    let missing: Vec<&str> = ["cann", "matching", "odometry"]
        .into_iter()
        .filter(|m| !out.join(format!("loc-{m}.json")).is_file())
        .collect();
    if !missing.is_empty() {
        let mut cmd = Command::new(&vfnav);
        cmd.args(["loc-eval", "--plans"])
            .arg(&houses)
            .args(["--method", &missing.join(","), "--trajectories-per-plan", &loc_per.to_string()])
            .args(["--seed", "0", "--out"])
            .arg(out.join("loc-{method}.json"));
        // One line for the pass, named by the files it writes. One of the longest runs: started
        // third, once `vfnav` on the houses has cached their map descriptors.
        let files: Vec<String> = missing.iter().map(|m| format!("loc-{m}.json")).collect();
        runs.insert(runs.len().min(2), Run { name: out.join(files.join(" + ")), cmd });
    }
    run_all(&out, runs, jobs)?;
    run(Command::new(&vfnav).arg("tables").arg(&out).arg("--out").arg(out.join("tables.md")))?;
    run(Command::new(&vfnav)
        .arg("figure")
        .arg("--plan")
        .arg(houses.join("house-1000000.json"))
        .args(["--episode", "0", "--out"])
        .arg(&out))?;
    say(&format!(
        "eval done in {:.0} s: {} (tables.md, fig6-methods.png, fig7-localization.png)",
        start.elapsed().as_secs_f64(),
        out.display()
    ));
    if ablations {
        // The full method again without each of the navigator's three additions to the paper.
        let t0 = std::time::Instant::now();
        // Each switch is a config file of fixtures/configs/.
        let mut runs = Vec::new();
        for name in ["unstick-off", "cross-off", "replan-off", "waypoints-off", "doors-off"] {
            let config = root.join("fixtures/configs").join(format!("{name}.toml"));
            runs.extend(nav(&out.join(name), "vfnav", &["--config".as_ref(), config.as_os_str()]));
        }
        run_all(&out, runs, jobs)?;
        say(&format!(
            "ablations done in {:.0} s: {}/{{unstick,cross,replan,waypoints,doors}}-off",
            t0.elapsed().as_secs_f64(),
            out.display()
        ));
    }
    if robustness {
        // One factor at a time over the houses and the R2V plans (docs/PROTOCOL.md).
        let t0 = std::time::Instant::now();
        let (h, r) = if quick { (1, 1) } else { (10, 3) };
        for (set, plans, n) in [("houses", &houses, h), ("r2v", &r2v, r)] {
            run(Command::new(&vfnav)
                .args(["robustness", "--plans"])
                .arg(plans)
                .arg("--out")
                .arg(out.join("robustness").join(set))
                .args(["--episodes-per-plan", &n.to_string(), "--seed", "0"]))?;
        }
        say(&format!(
            "robustness done in {:.0} s: {}/robustness/{{houses,r2v}}/robustness.md",
            t0.elapsed().as_secs_f64(),
            out.display()
        ));
    }
    Ok(())
}

/// `cargo xtask eval`'s runs at a time by default: this machine's two cores (each run's episode
/// threads use both, but not all the time).
const EVAL_JOBS: usize = 2;

/// One run of the benchmark: the results file it writes (its name in the logs) and its command.
struct Run {
    name: PathBuf,
    cmd: Command,
}

/// Runs `runs`, `jobs` at a time in their order, each one's output into
/// `out/logs/<results file>.log`; a line when each starts and ends, its seconds in
/// `out/timings.tsv`. A failed run stops new ones from starting; the running ones finish (their
/// results are whole or resumable), then the failure is reported with the end of its log.
fn run_all(out: &Path, runs: Vec<Run>, jobs: usize) -> anyhow::Result<()> {
    let logs = out.join("logs");
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    let mut queue: std::collections::VecDeque<Run> = runs.into();
    let mut running: Vec<(PathBuf, PathBuf, std::process::Child, std::time::Instant)> = Vec::new();
    let mut failed: Option<anyhow::Error> = None;
    while !(queue.is_empty() || failed.is_some()) || !running.is_empty() {
        while running.len() < jobs.max(1) && failed.is_none() {
            let Some(mut r) = queue.pop_front() else { break };
            let rel = r.name.strip_prefix(out).unwrap_or(&r.name).display().to_string();
            let log = logs.join(format!("{}.log", rel.replace(['/', ' '], "_")));
            let file = std::fs::File::create(&log).with_context(|| format!("creating {}", log.display()))?;
            let err = file.try_clone().with_context(|| format!("opening {}", log.display()))?;
            say(&format!("running {:?} (output: {})", r.cmd, log.display()));
            let child =
                r.cmd.stdout(file).stderr(err).spawn().with_context(|| format!("starting {:?}", r.cmd))?;
            running.push((r.name, log, child, std::time::Instant::now()));
        }
        let mut k = 0;
        while k < running.len() {
            let status =
                running[k].2.try_wait().with_context(|| format!("waiting for {}", running[k].0.display()))?;
            let Some(status) = status else {
                k += 1;
                continue;
            };
            let (name, log, _, t0) = running.swap_remove(k);
            if status.success() {
                log_time(out, &name, t0)?;
                say(&format!("{} done in {:.0} s", name.display(), t0.elapsed().as_secs_f64()));
            } else if failed.is_none() {
                let text = std::fs::read_to_string(&log).unwrap_or_default();
                let lines: Vec<&str> = text.lines().collect();
                let tail = &lines[lines.len().saturating_sub(5)..];
                failed = Some(anyhow::anyhow!(
                    "the run for {} failed ({status}); the end of {}:\n{}",
                    name.display(),
                    log.display(),
                    tail.join("\n")
                ));
                if !running.is_empty() {
                    say("a run failed: waiting for the running ones, starting no more");
                }
            }
        }
        if !running.is_empty() {
            std::thread::sleep(std::time::Duration::from_millis(200));
        }
    }
    failed.map_or(Ok(()), Err)
}

/// Appends a finished run's wall-clock seconds to `out/timings.tsv` (results file, seconds): a
/// resumed benchmark keeps the lines of the runs it kept.
fn log_time(out: &Path, res: &Path, t0: std::time::Instant) -> anyhow::Result<()> {
    use std::io::Write as _;
    let path = out.join("timings.tsv");
    let rel = res.strip_prefix(out).unwrap_or(res);
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .with_context(|| format!("opening {}", path.display()))?;
    writeln!(f, "{}\t{:.1}", rel.display(), t0.elapsed().as_secs_f64())
        .with_context(|| format!("writing {}", path.display()))
}

/// The committed model files, by producer.
const MODELS: &[&str] = &[
    "fixtures/models/image_encoder.pt",
    "fixtures/models/map_encoder.pt",
    "fixtures/models/descriptor.json",
    "fixtures/models/descriptor_report.json",
    "fixtures/models/policy.pt",
    "fixtures/models/policy.json",
    "fixtures/models/policy_report.json",
    "fixtures/models/policy.pt.ckpt/policy.ot",
    "fixtures/models/policy.pt.ckpt/progress.json",
    "fixtures/models/layout.pt",
    "fixtures/models/layout.json",
    "fixtures/models/layout-members/base.json",
    "fixtures/models/layout-members/base.pt.ckpt/layout.ot",
    "fixtures/models/layout-members/base.pt.ckpt/progress.json",
    "fixtures/models/layout-members/fit1500.json",
    "fixtures/models/layout-members/fit1500.pt.ckpt/layout.ot",
    "fixtures/models/layout-members/fit1500.pt.ckpt/progress.json",
    "fixtures/models/layout-members/fit3000.json",
    "fixtures/models/layout-members/fit3000.pt.ckpt/layout.ot",
    "fixtures/models/layout-members/fit3000.pt.ckpt/progress.json",
];

/// The runs the committed layout network averages (docs/LAYOUT.md): a name under
/// `fixtures/models/layout-members/`, then `train-layout`'s options.
const LAYOUT_MEMBERS: &[(&str, &[&str])] = &[
    ("base", &["--steps", "3000"]),
    (
        "fit1500",
        &[
            "--init-from",
            "fixtures/models/layout-members/base.pt.ckpt/layout.ot",
            "--steps",
            "1500",
            "--fittings",
        ],
    ),
    (
        "fit3000",
        &[
            "--init-from",
            "fixtures/models/layout-members/base.pt.ckpt/layout.ot",
            "--steps",
            "3000",
            "--fittings",
        ],
    ),
];

fn fixtures(root: &Path, check: bool) -> anyhow::Result<()> {
    if check {
        let missing: Vec<&str> = MODELS.iter().copied().filter(|m| !root.join(m).is_file()).collect();
        if !missing.is_empty() {
            bail!("missing {}: run `cargo xtask fixtures` and commit", missing.join(", "));
        }
        say("all committed models are present");
        return Ok(());
    }
    setup(root)?;
    run(cargo().args(["build", "--release", "-p", "vfnav-app"]))?;
    let vfnav = root.join("target/release/vfnav");
    run(Command::new(&vfnav).args(["train-descriptors", "--out-dir", "fixtures/models"]))?;
    run(Command::new(&vfnav).args(["train-policy", "--out", "fixtures/models/policy.pt"]))?;
    let mut ckpts = Vec::new();
    for (name, opts) in LAYOUT_MEMBERS {
        let out = format!("fixtures/models/layout-members/{name}.pt");
        run(Command::new(&vfnav).args(["train-layout", "--out", &out]).args(*opts))?;
        ckpts.push(format!("{out}.ckpt"));
    }
    run(Command::new(&vfnav)
        .args(["train-layout", "--out", "fixtures/models/layout.pt", "--average-of"])
        .arg(ckpts.join(",")))?;
    say("models written to fixtures/models/: commit them");
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    fn shell(name: &str, script: &str) -> Run {
        let mut cmd = Command::new("sh");
        cmd.args(["-c", script]);
        Run { name: PathBuf::from(name), cmd }
    }

    fn scratch(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("xtask-run-all-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// Every run runs, `jobs` at a time, each one's output in its own log and its seconds in
    /// timings.tsv; names are taken relative to the output folder. Each run lists the runs
    /// started before it ends: two at a time the first two see each other, one at a time none
    /// sees a later one.
    #[test]
    fn runs_run_jobs_at_a_time_each_with_its_log_and_time() {
        for jobs in [1, 2] {
            let out = scratch(&format!("ok{jobs}"));
            let d = out.display();
            let runs = (0..3)
                .map(|k| {
                    let script =
                        format!("touch {d}/started-{k}; sleep 0.5; echo run {k}; ls {d} | grep -c started");
                    shell(&out.join(format!("nav-{k}.json")).display().to_string(), &script)
                })
                .collect();
            run_all(&out, runs, jobs).unwrap();
            let mut seen = Vec::new();
            for k in 0..3 {
                let log = std::fs::read_to_string(out.join(format!("logs/nav-{k}.json.log"))).unwrap();
                let lines: Vec<&str> = log.lines().collect();
                assert_eq!(lines[0], format!("run {k}"));
                seen.push(lines[1].parse::<usize>().unwrap());
            }
            if jobs == 1 {
                assert_eq!(seen, [1, 2, 3]);
            } else {
                assert_eq!(seen[..2], [2, 2], "the first two ran together");
                assert_eq!(seen[2], 3);
            }
            let times = std::fs::read_to_string(out.join("timings.tsv")).unwrap();
            let mut names: Vec<&str> = times.lines().map(|l| l.split('\t').next().unwrap()).collect();
            names.sort_unstable();
            assert_eq!(names, ["nav-0.json", "nav-1.json", "nav-2.json"]);
            std::fs::remove_dir_all(&out).unwrap();
        }
    }

    /// A failed run starts no more runs, lets the running one finish, and is reported with the
    /// end of its log; its time is not logged.
    #[test]
    fn a_failed_run_starts_no_more_and_shows_its_log() {
        let out = scratch("fail");
        let runs = vec![
            shell("a.json", "sleep 0.3; echo a done"),
            shell("b.json", "echo first line; echo boom >&2; exit 3"),
            shell("c.json", "echo c"),
        ];
        let err = run_all(&out, runs, 2).unwrap_err().to_string();
        assert!(err.contains("b.json") && err.contains("boom") && err.contains("first line"), "{err}");
        assert_eq!(std::fs::read_to_string(out.join("logs/a.json.log")).unwrap().trim(), "a done");
        assert!(!out.join("logs/c.json.log").exists(), "no run starts after a failure");
        let times = std::fs::read_to_string(out.join("timings.tsv")).unwrap();
        assert_eq!(times.lines().map(|l| l.split('\t').next().unwrap()).collect::<Vec<_>>(), ["a.json"]);
        std::fs::remove_dir_all(&out).unwrap();
    }
}
