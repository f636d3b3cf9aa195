//! A mutation fuzzer over every reader of outside data — `.npy`, PNG16, MCAP (recordings, robot
//! recordings with CameraInfo and TF, and shards), model and classifier files, the manifest,
//! `truth.json`, garment labels JSON, camera calibration files (YAML and JSON) and a shard's
//! draped mesh (its `drape.ply` attachment, which training reads for the hanging shapes) —
//! that runs on stable Rust (cargo-fuzz needs a nightly compiler). Each case is a seed of the
//! committed corpus (`tests/fuzz-corpus/READER/`) changed by one to four mutations: bit flips,
//! interesting bytes, truncation, splices from other seeds, insertions, deletions, duplicated
//! runs, length fields inflated to huge values, and numbers in text replaced by extreme ones.
//! Model and classifier files are also mutated inside their checksummed payload and sealed
//! again, so that the edits reach the decoder rather than stop at the checksum.
//!
//! A case passes when the reader returns a typed error, or a value that holds together (an
//! image's pixel count matches its size, a model builds a recogniser). A finding is a panic
//! (caught per case), an abort (an allocation past the memory cap, a stack overflow), a hang
//! (a case running past [`CASE_LIMIT`]) or an incoherent value; its input is kept in the
//! findings directory and the run fails. Each run starts with every seed unchanged, so a
//! finding, once fixed, is added to the corpus (`found-*`) and stays fixed.
//!
//! Each reader runs in its own child process of this binary, under an address-space cap
//! (`RLIMIT_AS`, [`MEMORY_CAP`]), so an unbounded allocation ends that child, which the parent
//! reports, instead of the machine. The mutations are a deterministic function of the seed
//! (`--seed`), so a run explores the same cases in the same order; the budget is time.
//!
//! ```text
//! cargo test --release --test fuzz_readers                      # CI: a few seconds per reader
//! cargo test --release --test fuzz_readers -- --seconds 600     # 10 minutes per reader
//! cargo test --release --test fuzz_readers -- --reader npy,png16 --seconds 60 --seed 7
//! cargo test --release --test fuzz_readers -- --reader model --replay FILE
//! cargo test --release --test fuzz_readers -- --write-corpus tests/fuzz-corpus
//! ```

use drape::dataset::{self, ShardMeta, TOPIC_DEPTH};
use drape::pipeline::input;
use drape::pipeline::model::{MODEL_MAGIC, Model};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// The address space a reader's process may use: far above what any seed needs (the largest
/// image the limits admit, 64 Mpx, decodes into 256 MB), far below what an unbounded length
/// field would ask for.
const MEMORY_CAP: u64 = 4 << 30;
/// The longest a single case may run before it counts as a hang (the machine is shared).
const CASE_LIMIT: Duration = Duration::from_secs(60);
/// CI's budget per reader, seconds (all ten readers: about a minute).
const CI_SECONDS: u64 = 6;

type Check = fn(&Path, &[u8]) -> Result<(), String>;

/// One reader: its corpus directory, the file name a case is written as, and its check.
struct Reader {
    name: &'static str,
    file: &'static str,
    check: Check,
    /// The envelope magic of files whose payload is also mutated and sealed again.
    sealed: Option<&'static [u8; 8]>,
}

const READERS: [Reader; 10] = [
    Reader {
        name: "npy",
        file: "case.npy",
        check: check_npy,
        sealed: None,
    },
    Reader {
        name: "png16",
        file: "case.png",
        check: check_png,
        sealed: None,
    },
    Reader {
        name: "mcap",
        file: "case.mcap",
        check: check_mcap,
        sealed: None,
    },
    Reader {
        name: "model",
        file: "case.drape",
        check: check_model,
        sealed: Some(MODEL_MAGIC),
    },
    Reader {
        name: "classifier",
        file: "case.cls",
        check: check_classifier,
        sealed: Some(classifier::MAGIC),
    },
    Reader {
        name: "manifest",
        file: "manifest.json",
        check: check_manifest,
        sealed: None,
    },
    Reader {
        name: "truth",
        file: "truth.json",
        check: check_truth,
        sealed: None,
    },
    Reader {
        name: "labels",
        file: "case.labels.json",
        check: check_labels,
        sealed: None,
    },
    Reader {
        name: "calibration",
        file: "case.calibration",
        check: check_calibration,
        sealed: None,
    },
    Reader {
        name: "ply",
        file: "drape.ply",
        check: check_ply,
        sealed: None,
    },
];

/// The vertex count of the corpus's drape PLY (the towel at the coarsest mesh): the garment
/// instance a shard's mesh must match.
const PLY_VERTICES: usize = 217;

fn check_ply(path: &Path, bytes: &[u8]) -> Result<(), String> {
    if let Ok(v) = dataset::shard::drape_vertices(path, bytes, PLY_VERTICES)
        && (v.len() != PLY_VERTICES || v.iter().flatten().any(|c| !c.is_finite()))
    {
        return Err(format!("{} vertices read, or one not finite", v.len()));
    }
    Ok(())
}

fn coherent_image(img: &input::DepthImage) -> Result<(), String> {
    if img.depth.len() != img.width * img.height
        || img.width * img.height > drape::limits::MAX_PIXELS
    {
        return Err(format!(
            "an image of {} × {} with {} depth values",
            img.width,
            img.height,
            img.depth.len()
        ));
    }
    Ok(())
}

/// An image reader's value holds together, and its size is the one its header alone gave.
fn check_image(
    path: &Path,
    read: fn(&Path) -> drape::Result<input::DepthImage>,
) -> Result<(), String> {
    let head = input::frame_dimensions(path);
    let Ok(img) = read(path) else { return Ok(()) };
    coherent_image(&img)?;
    match head {
        Ok(d) if d == (img.width, img.height) => Ok(()),
        h => Err(format!(
            "header read as {h:?}, the file as {}×{}",
            img.width, img.height
        )),
    }
}

fn check_npy(path: &Path, _: &[u8]) -> Result<(), String> {
    check_image(path, input::read_npy)
}

fn check_png(path: &Path, _: &[u8]) -> Result<(), String> {
    check_image(path, input::read_png16)
}

fn check_mcap(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let _ = drape::integrity::verify_mcap(bytes);
    if let Ok(frames) = input::read_mcap(path, TOPIC_DEPTH) {
        if frames.len() > drape::limits::MAX_FRAMES {
            return Err(format!("{} frames", frames.len()));
        }
        frames.iter().try_for_each(coherent_image)?;
    }
    // A robot's recording: its CameraInfo, the gripper's place from TF, the answer's frame.
    let robot = input::ReadOptions {
        gripper_frame: Some("gripper".into()),
        target_frame: Some("world".into()),
        ..input::ReadOptions::topic(TOPIC_DEPTH)
    };
    if let Ok(frames) = input::read_mcap_with(path, &robot) {
        if frames.len() > drape::limits::MAX_FRAMES {
            return Err(format!("{} frames", frames.len()));
        }
        for f in &frames {
            coherent_image(f)?;
            if let Some(c) = &f.camera
                && !(c.pinhole.fx.is_finite() && c.pinhole.fx > 0.0)
            {
                return Err(format!("a frame's focal length {}", c.pinhole.fx));
            }
        }
    }
    if let Ok(shard) = dataset::read_shard(path) {
        for v in &shard.views {
            let n = v.intrinsics.width as usize * v.intrinsics.height as usize;
            if v.depth.len() != n || v.mask.len() != n {
                return Err(format!(
                    "a view of {n} pixels with {} depths",
                    v.depth.len()
                ));
            }
        }
        // What a person does first with a shard.
        let _ = drape::preview::contact_sheet(&shard, drape::limits::MIN_TILE_PX);
    }
    Ok(())
}

fn check_model(path: &Path, _: &[u8]) -> Result<(), String> {
    if let Ok(m) = Model::load(path) {
        // A model that loads has passed its consistency checks: it must build a recogniser.
        drape::pipeline::recognize::Recognizer::new(&m)
            .map_err(|e| format!("a model that loads gives no recogniser: {e}"))?;
    }
    Ok(())
}

fn check_classifier(path: &Path, _: &[u8]) -> Result<(), String> {
    let _ = classifier::TwoLayerClassifier::load(path);
    let _ = classifier::LinearSvm::load(path);
    let _ = classifier::RbfSvm::load(path);
    Ok(())
}

/// A calibration that reads holds a pinhole camera a frame can use, or is refused by it.
fn check_calibration(path: &Path, _: &[u8]) -> Result<(), String> {
    use drape::pipeline::camera::read_calibration;
    if let Ok(c) = read_calibration(path) {
        let (w, h) = c.size.unwrap_or((640, 480));
        if w == 0 || h == 0 || w > drape::limits::MAX_SIDE || h > drape::limits::MAX_SIDE {
            return Err(format!("a calibration of {w} × {h} pixels"));
        }
        // Either the frame accepts it, or a typed error says why.
        let _ = c.check_frame("case", "frame", w, h);
        let _ = c.pinhole.validate("case", w, h);
    }
    Ok(())
}

fn check_manifest(path: &Path, _: &[u8]) -> Result<(), String> {
    if dataset::read_manifest(path).is_ok()
        && let Ok(ds) = dataset::Dataset::open(path.parent().unwrap_or(Path::new(".")))
    {
        // The shards it lists are absent: each must be an error, not a panic.
        for s in ds.shards() {
            if s.is_ok() {
                return Err("a shard that does not exist was read".into());
            }
        }
    }
    Ok(())
}

fn check_truth(path: &Path, _: &[u8]) -> Result<(), String> {
    let dir = path.parent().unwrap_or(Path::new("."));
    if let Ok(t) = drape::pipeline::external::read_truth(dir)
        && (t.grasps.is_empty() || t.grasps.len() > drape::pipeline::external::MAX_GRASPS)
    {
        return Err(format!("{} grasps accepted", t.grasps.len()));
    }
    Ok(())
}

fn check_labels(path: &Path, _: &[u8]) -> Result<(), String> {
    let obj = path.with_file_name("garment.obj");
    if let Ok(g) = cloth_sim::garment::io::load(&obj, path) {
        for l in &g.labels {
            if l.vertex as usize >= g.vertices.len() {
                return Err(format!(
                    "label {} at vertex {} of {}",
                    l.id,
                    l.vertex,
                    g.vertices.len()
                ));
            }
        }
    }
    Ok(())
}

/// SplitMix64: a small, fast, well-mixed deterministic generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const BIG: [u64; 8] = [
    0,
    1,
    0x7f,
    0xffff,
    0x7fff_ffff,
    0xffff_ffff,
    1 << 40,
    u64::MAX,
];
const NUMBERS: [&str; 10] = [
    "0",
    "-1",
    "1e309",
    "-1e309",
    "4294967296",
    "18446744073709551616",
    "99999999999",
    "NaN",
    "0.0000001",
    "65535",
];

/// One to four mutations of `input`; `others` are the reader's other seeds (for splices).
fn mutate(rng: &mut Rng, input: &[u8], others: &[Vec<u8>]) -> Vec<u8> {
    let mut b = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        let n = b.len();
        let at = rng.below(n + 1);
        match rng.below(9) {
            0 if n > 0 => b[at.min(n - 1)] ^= 1 << rng.below(8),
            1 if n > 0 => b[at.min(n - 1)] = [0, 0xff, 0x7f, 0x80, b'9', b'-'][rng.below(6)],
            2 => b.truncate(at),
            3 => {
                let o = &others[rng.below(others.len())];
                let s = rng.below(o.len() + 1);
                let e = (s + rng.below(64)).min(o.len());
                let end = (at + rng.below(64)).min(n);
                b.splice(at..end, o[s..e].iter().copied());
            }
            4 => {
                let k = 1 + rng.below(16);
                let ins: Vec<u8> = (0..k).map(|_| rng.next() as u8).collect();
                b.splice(at..at, ins);
            }
            5 => {
                let end = (at + 1 + rng.below(32)).min(n);
                b.drain(at.min(end)..end);
            }
            6 => {
                // A length or count field inflated: 2, 4 or 8 bytes little-endian.
                let v = BIG[rng.below(BIG.len())].to_le_bytes();
                let w = [2, 4, 8][rng.below(3)];
                for (i, x) in v.iter().take(w).enumerate() {
                    if let Some(slot) = b.get_mut(at + i) {
                        *slot = *x;
                    }
                }
            }
            7 => {
                // A number in text (JSON, a .npy header) made extreme.
                let digits: Vec<usize> = (0..n).filter(|&i| b[i].is_ascii_digit()).collect();
                if !digits.is_empty() {
                    let s = digits[rng.below(digits.len())];
                    let mut e = s;
                    while e < n && (b[e].is_ascii_digit() || b[e] == b'.') {
                        e += 1;
                    }
                    let num = NUMBERS[rng.below(NUMBERS.len())].as_bytes().to_vec();
                    b.splice(s..e, num);
                }
            }
            _ => {
                let end = (at + 1 + rng.below(64)).min(n);
                let run = b[at.min(end)..end].to_vec();
                let to = rng.below(b.len() + 1);
                b.splice(to..to, run);
            }
        }
    }
    b
}

/// A mutation inside an envelope's payload, sealed again with its magic and format, so that
/// the decoder sees it (half the cases of a sealed reader).
fn mutate_sealed(rng: &mut Rng, input: &[u8], others: &[Vec<u8>], magic: &[u8; 8]) -> Vec<u8> {
    let h = envelope::HEADER_LEN;
    if input.len() < h || rng.below(2) == 0 {
        return mutate(rng, input, others);
    }
    let format = u32::from_le_bytes([input[8], input[9], input[10], input[11]]);
    let payloads: Vec<Vec<u8>> = others
        .iter()
        .filter(|o| o.len() >= h)
        .map(|o| o[h..].to_vec())
        .collect();
    envelope::seal(magic, format, &mutate(rng, &input[h..], &payloads))
}

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-corpus")
}

fn seeds(reader: &Reader) -> Result<Vec<Vec<u8>>, String> {
    let dir = corpus_dir().join(reader.name);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.file_name().is_some_and(|n| n != "garment.obj"))
        .collect();
    files.sort();
    let out: Vec<Vec<u8>> = files.iter().filter_map(|f| std::fs::read(f).ok()).collect();
    if out.is_empty() {
        return Err(format!("no seed in {}", dir.display()));
    }
    Ok(out)
}

/// The start of the case now running, ms since the run began (`u64::MAX` between cases).
static CASE_START: AtomicU64 = AtomicU64::new(u64::MAX);

fn cap_memory() {
    let lim = libc::rlimit {
        rlim_cur: MEMORY_CAP,
        rlim_max: MEMORY_CAP,
    };
    // SAFETY: setrlimit reads the struct it is given; no memory is shared.
    let r = unsafe { libc::setrlimit(libc::RLIMIT_AS, &lim) };
    assert_eq!(r, 0, "setrlimit(RLIMIT_AS) failed");
}

/// A case that runs past [`CASE_LIMIT`] ends the process: the parent reports the hang and
/// keeps the case (the scratch file holds it).
fn watchdog(t0: Instant, case_file: PathBuf) {
    std::thread::spawn(move || {
        loop {
            std::thread::sleep(Duration::from_millis(500));
            let s = CASE_START.load(Ordering::Relaxed);
            if s != u64::MAX && t0.elapsed().as_millis() as u64 - s > CASE_LIMIT.as_millis() as u64
            {
                eprintln!(
                    "hang: a case ran past {CASE_LIMIT:?}: {}",
                    case_file.display()
                );
                std::process::exit(3);
            }
        }
    });
}

/// The child: runs one reader for `seconds` (or replays one file), under the memory cap.
fn worker(
    reader: &Reader,
    seconds: f64,
    seed: u64,
    scratch: &Path,
    replay: Option<&Path>,
) -> ExitCode {
    cap_memory();
    let seeds = match seeds(reader) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    std::fs::create_dir_all(scratch).expect("scratch directory");
    if reader.name == "labels" {
        let obj = corpus_dir().join("labels/garment.obj");
        std::fs::copy(&obj, scratch.join("garment.obj")).expect("the corpus's garment.obj");
    }
    let case = scratch.join(reader.file);
    let t0 = Instant::now();
    watchdog(t0, case.clone());
    let findings = scratch.join("findings");
    let mut rng = Rng(seed ^ 0x5eed);
    let (mut cases, mut found) = (0u64, 0u64);
    while replay.is_none() && t0.elapsed().as_secs_f64() < seconds || replay.is_some() && cases == 0
    {
        let bytes = match replay {
            Some(f) => std::fs::read(f).expect("the replayed file"),
            // Every seed as it is first: among them the findings of earlier runs.
            None if (cases as usize) < seeds.len() => seeds[cases as usize].clone(),
            None => {
                let base = &seeds[rng.below(seeds.len())];
                match reader.sealed {
                    Some(m) => mutate_sealed(&mut rng, base, &seeds, m),
                    None => mutate(&mut rng, base, &seeds),
                }
            }
        };
        if std::fs::write(&case, &bytes).is_err() {
            eprintln!("cannot write {}", case.display());
            return ExitCode::from(2);
        }
        CASE_START.store(t0.elapsed().as_millis() as u64, Ordering::Relaxed);
        let r = std::panic::catch_unwind(|| (reader.check)(&case, &bytes));
        CASE_START.store(u64::MAX, Ordering::Relaxed);
        cases += 1;
        let why = match r {
            Ok(Ok(())) => continue,
            Ok(Err(e)) => e,
            Err(_) => "panic".to_string(),
        };
        found += 1;
        let _ = std::fs::create_dir_all(&findings);
        let kept = findings.join(format!("{}-{cases}", reader.name));
        let _ = std::fs::write(&kept, &bytes);
        eprintln!("finding ({why}): {}", kept.display());
    }
    println!(
        "fuzz {}: {cases} cases in {:.1} min, {found} findings",
        reader.name,
        t0.elapsed().as_secs_f64() / 60.0
    );
    if found == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

/// The parent: every reader (or those named, comma-separated) in a child process, one after
/// the other, each failure named.
fn coordinate(only: Option<&str>, seconds: f64, seed: u64) -> ExitCode {
    let exe = std::env::current_exe().expect("the test binary's path");
    // Every case is written to a file (the readers take paths): memory-backed where there is one.
    let shm = Path::new("/dev/shm");
    let tmp = if shm.is_dir() {
        shm.to_path_buf()
    } else {
        std::env::temp_dir()
    };
    let root = tmp.join(format!("drape-fuzz-{}", std::process::id()));
    let mut failed = Vec::new();
    let chosen = |r: &&Reader| only.is_none_or(|o| o.split(',').any(|x| x == r.name));
    for r in READERS.iter().filter(chosen) {
        let scratch = root.join(r.name);
        let mut child = Command::new(&exe)
            .args(["--child", r.name, "--seconds", &seconds.to_string()])
            .args(["--seed", &seed.to_string(), "--scratch"])
            .arg(&scratch)
            .spawn()
            .expect("the fuzzing child process starts");
        let deadline = Instant::now() + Duration::from_secs_f64(seconds) + CASE_LIMIT * 2;
        let status = loop {
            match child.try_wait() {
                Ok(Some(s)) => break Some(s),
                Ok(None) if Instant::now() > deadline => {
                    let _ = child.kill();
                    let _ = child.wait();
                    break None;
                }
                Ok(None) => std::thread::sleep(Duration::from_millis(200)),
                Err(_) => break None,
            }
        };
        match status {
            Some(s) if s.success() => {}
            s => {
                // An abort or a kill leaves the case that caused it in the scratch file.
                eprintln!(
                    "fuzz {}: FAILED ({}); the case: {}",
                    r.name,
                    s.map_or("no exit: killed at the deadline".into(), |s| s.to_string()),
                    scratch.join(r.file).display()
                );
                failed.push(r.name);
            }
        }
    }
    if failed.is_empty() {
        let _ = std::fs::remove_dir_all(&root);
        ExitCode::SUCCESS
    } else {
        eprintln!("findings in: {}", failed.join(", "));
        ExitCode::FAILURE
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |k: &str| {
        args.iter()
            .position(|a| a == k)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    if let Some(dir) = value("--write-corpus") {
        corpus::write(Path::new(&dir));
        return ExitCode::SUCCESS;
    }
    let seconds: f64 = value("--seconds")
        .map(|s| s.parse().expect("--seconds takes a number"))
        .unwrap_or(CI_SECONDS as f64);
    let seed: u64 = value("--seed")
        .map(|s| s.parse().expect("--seed takes a whole number"))
        .unwrap_or(0);
    if let Some(name) = value("--child") {
        let reader = READERS
            .iter()
            .find(|r| r.name == name)
            .expect("a known reader");
        let scratch = PathBuf::from(value("--scratch").expect("--scratch DIR"));
        return worker(reader, seconds, seed, &scratch, None);
    }
    if let Some(file) = value("--replay") {
        let name = value("--reader").expect("--replay needs --reader");
        let reader = READERS
            .iter()
            .find(|r| r.name == name)
            .expect("a known reader");
        let scratch =
            std::env::temp_dir().join(format!("drape-fuzz-replay-{}", std::process::id()));
        return worker(reader, 0.0, seed, &scratch, Some(Path::new(&file)));
    }
    // What `cargo test` passes to every test binary (a filter, --quiet, …) is ignored here.
    coordinate(value("--reader").as_deref(), seconds, seed)
}

/// How the committed seed corpus is made (`--write-corpus DIR`): small but real files of
/// every kind, so that mutations start from what the readers accept.
mod corpus {
    use super::*;

    fn put(dir: &Path, reader: &str, name: &str, bytes: &[u8]) {
        let d = dir.join(reader);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join(name), bytes).unwrap();
    }

    /// A garment-like object in front of a wall, `w × h`.
    fn scene(w: usize, h: usize) -> Vec<f32> {
        (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                if (w / 3..2 * w / 3).contains(&x) && (h / 8..7 * h / 8).contains(&y) {
                    1.0 + 0.002 * x as f32 + 0.001 * y as f32
                } else {
                    3.0
                }
            })
            .collect()
    }

    /// The bytes a writer puts in a file named `name` (writers choose the format by extension).
    fn via_file(name: &str, write: impl FnOnce(&Path)) -> Vec<u8> {
        let p = std::env::temp_dir().join(format!("drape-corpus-{}-{name}", std::process::id()));
        write(&p);
        let b = std::fs::read(&p).unwrap();
        std::fs::remove_file(&p).unwrap();
        b
    }

    fn images(dir: &Path) {
        let d = scene(40, 32);
        put(
            dir,
            "npy",
            "f4.npy",
            &via_file("f4.npy", |p| input::write_npy_f32(p, 40, 32, &d).unwrap()),
        );
        put(
            dir,
            "png16",
            "depth.png",
            &via_file("depth.png", |p| input::write_png16(p, 40, 32, &d).unwrap()),
        );
        // uint16 millimetres and float64 metres, as numpy writes them.
        for (descr, bytes) in [
            (
                "<u2",
                d.iter()
                    .flat_map(|v| ((v * 1000.0) as u16).to_le_bytes())
                    .collect::<Vec<u8>>(),
            ),
            (
                "<f8",
                d.iter().flat_map(|v| (*v as f64).to_le_bytes()).collect(),
            ),
        ] {
            let mut header =
                format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': (32, 40), }}");
            while (10 + header.len() + 1) % 64 != 0 {
                header.push(' ');
            }
            header.push('\n');
            let mut b = b"\x93NUMPY\x01\x00".to_vec();
            b.extend_from_slice(&(header.len() as u16).to_le_bytes());
            b.extend_from_slice(header.as_bytes());
            b.extend_from_slice(&bytes);
            put(dir, "npy", &format!("{}.npy", &descr[1..]), &b);
        }
    }

    fn meta() -> ShardMeta {
        serde_json::from_value(serde_json::json!({
            "garment": "shorts", "category": "shorts", "label": 1, "size": "M",
            "material": "{}", "sensor": "ideal", "seed": 0, "drape_stats": "{}",
            "code_version": "corpus", "shard_file": "shorts_001.mcap",
        }))
        .unwrap()
    }

    /// MCAP options without CRCs and without compression (CRC 0 is "not computed"), so that
    /// mutations reach the records rather than stop at a checksum.
    fn plain_options() -> mcap::WriteOptions {
        mcap::WriteOptions::new()
            .compression(None)
            .calculate_chunk_crcs(false)
            .calculate_data_section_crc(false)
            .calculate_summary_section_crc(false)
    }

    /// A recording without CRCs and without compression (CRC 0 is "not computed" in MCAP),
    /// so that mutations reach the records rather than stop at a checksum.
    fn plain_recording(frames: usize) -> Vec<u8> {
        let mut out = std::io::Cursor::new(Vec::new());
        let mut w = plain_options().create(&mut out).unwrap();
        let sid = w
            .add_schema("sensor_msgs/msg/Image", "ros2msg", b"")
            .unwrap();
        let ch = w
            .add_channel(sid, TOPIC_DEPTH, "cdr", &Default::default())
            .unwrap();
        let d = scene(36, 32);
        for (k, encoding) in ["32FC1", "16UC1"].iter().cycle().take(frames).enumerate() {
            let data: Vec<u8> = if *encoding == "32FC1" {
                d.iter().flat_map(|v| v.to_le_bytes()).collect()
            } else {
                d.iter()
                    .flat_map(|v| ((v * 1000.0) as u16).to_le_bytes())
                    .collect()
            };
            let img = drape::ros2::Image {
                header: drape::ros2::Header::at(k as u64, "camera"),
                height: 32,
                width: 36,
                encoding: encoding.to_string(),
                is_bigendian: 0,
                step: 36 * if *encoding == "32FC1" { 4 } else { 2 },
                data,
            };
            let header = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: k as u32,
                log_time: k as u64,
                publish_time: k as u64,
            };
            w.write_to_known_channel(&header, &img.encode()).unwrap();
        }
        w.finish().unwrap();
        drop(w);
        out.into_inner()
    }

    fn recordings(dir: &Path) {
        // Two views of the scene, 8 × 6, seen from two heights.
        let (w, h) = (8u32, 6u32);
        let depth = scene(w as usize, h as usize);
        let intrinsics = dataset::Pinhole {
            width: w,
            height: h,
            fx: 7.0,
            fy: 7.0,
            cx: 3.5,
            cy: 2.5,
        };
        let views: Vec<dataset::ViewRecord> = (1..=2u8)
            .map(|g| dataset::ViewRecord {
                intrinsics,
                mask: depth
                    .iter()
                    .map(|&d| if d < 2.0 { 255 } else { 0 })
                    .collect(),
                depth: depth.clone(),
                position: [0.0, -1.5, 0.4 * g as f64],
                orientation: [0.0, 0.0, 0.0, 1.0],
                height_group: g,
                azimuth_deg: 0.0,
            })
            .collect();
        let shard = via_file("shard.mcap", |p| {
            dataset::write_shard(p, &meta(), &views, Some(b"ply")).unwrap()
        });
        put(dir, "mcap", "shard.mcap", &shard);
        put(dir, "mcap", "recording.mcap", &plain_recording(2));
        put(dir, "mcap", "robot.mcap", &robot_recording());
    }

    /// A robot's recording, plain like [`plain_recording`]: a depth image, its CameraInfo,
    /// the gripper on `/tf` and the camera on `/tf_static`, two frames.
    fn robot_recording() -> Vec<u8> {
        use drape::ros2::{CameraInfo, Header, Image, TfMessage, TransformStamped};
        let mut out = std::io::Cursor::new(Vec::new());
        let mut w = plain_options().create(&mut out).unwrap();
        let mut channel = |topic: &str, ty: &str| {
            let sid = w.add_schema(ty, "ros2msg", b"").unwrap();
            w.add_channel(sid, topic, "cdr", &Default::default())
                .unwrap()
        };
        let c_img = channel(TOPIC_DEPTH, "sensor_msgs/msg/Image");
        let c_info = channel(dataset::TOPIC_INFO, "sensor_msgs/msg/CameraInfo");
        let c_tf = channel("/tf", "tf2_msgs/msg/TFMessage");
        let c_static = channel("/tf_static", "tf2_msgs/msg/TFMessage");
        let (width, height) = (36u32, 32u32);
        let d = scene(width as usize, height as usize);
        let tf = |t: u64, parent: &str, child: &str, xyz: [f64; 3]| TfMessage {
            transforms: vec![TransformStamped {
                header: Header::at(t, parent),
                child_frame_id: child.into(),
                translation: xyz,
                rotation: [0.0, 0.0, 0.0, 1.0],
            }],
        };
        let mut messages = vec![(
            c_static,
            0,
            tf(0, "world", "camera", [0.0, -1.5, 0.0]).encode(),
        )];
        for k in 0..2u64 {
            let header = Header::at(k, "camera");
            let img = Image {
                header: header.clone(),
                height,
                width,
                encoding: "32FC1".into(),
                is_bigendian: 0,
                step: width * 4,
                data: d.iter().flat_map(|v| v.to_le_bytes()).collect(),
            };
            let info = CameraInfo::pinhole(header, width, height, 30.0, 30.0, 17.5, 15.5);
            messages.push((
                c_tf,
                k,
                tf(k, "world", "gripper", [0.0, 0.0, 0.05]).encode(),
            ));
            messages.push((c_info, k, info.encode()));
            messages.push((c_img, k, img.encode()));
        }
        for (seq, (ch, t, data)) in messages.iter().enumerate() {
            let header = mcap::records::MessageHeader {
                channel_id: *ch,
                sequence: seq as u32,
                log_time: *t,
                publish_time: *t,
            };
            w.write_to_known_channel(&header, data).unwrap();
        }
        w.finish().unwrap();
        drop(w);
        out.into_inner()
    }

    fn trained(dir: &Path) {
        use drape::pipeline::synthetic::{SyntheticConfig, write_dataset};
        let tmp = std::env::temp_dir().join(format!("drape-corpus-data-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        write_dataset(
            &tmp,
            &SyntheticConfig {
                garments: vec!["shorts".into(), "jeans".into()],
                labels: vec![1, 2],
                width: 96,
                ..Default::default()
            },
        )
        .unwrap();
        let manifest = std::fs::read(tmp.join(dataset::MANIFEST)).unwrap();
        put(dir, "manifest", "manifest.json", &manifest);
        let mut cfg = drape::pipeline::PipelineConfig::small();
        cfg.dict.n_atoms = 8;
        cfg.pyramid.levels = vec![1, 2];
        cfg.classifier.layer1_features = classifier::Layer1Features::Columns { start: 0, len: 8 };
        let model =
            drape::pipeline::train::train(&tmp, &cfg, drape::progress::Progress::NONE).unwrap();
        put(
            dir,
            "model",
            "small.drape",
            &via_file("small.drape", |p| model.save(p).unwrap()),
        );
        put(
            dir,
            "classifier",
            "two_layer.cls",
            &via_file("two_layer.cls", |p| model.classifier.save(p).unwrap()),
        );
        std::fs::remove_dir_all(&tmp).unwrap();
    }

    fn texts(dir: &Path) {
        let truth = r#"{"grasps": [
  {"frames": "g0", "category": "shorts", "label": 3, "fx": 525.0},
  {"frames": "g1.npy", "category": "jeans", "garment": "jeans", "size": "M", "edge_length": 0.02, "grasp_vertex": 12},
  {"frames": "g2.mcap", "topic": "/camera/depth", "category": "sweater", "grasp_point": [0.1, -0.2, 0.0]}
]}"#;
        put(dir, "truth", "truth.json", truth.as_bytes());
        // The three calibration layouts `--intrinsics FILE` reads.
        let yaml = "image_width: 848\nimage_height: 480\ncamera_name: depth\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [430.0, 0.0, 423.5, 0.0, 430.0, 239.5, 0.0, 0.0, 1.0]\ndistortion_model: plumb_bob\n";
        put(dir, "calibration", "ros.yaml", yaml.as_bytes());
        let info =
            r#"{"width": 640, "height": 576, "k": [504.0, 0, 319.5, 0, 504.0, 287.5, 0, 0, 1]}"#;
        put(dir, "calibration", "camera_info.json", info.as_bytes());
        let plain = r#"{"fx": 525.0, "fy": 525.0, "cx": 319.5, "cy": 239.5}"#;
        put(dir, "calibration", "plain.json", plain.as_bytes());
        let g = cloth_sim::garment::build(
            "shorts",
            &cloth_sim::garment::TemplateConfig {
                edge_length: cloth_sim::garment::MAX_EDGE_LENGTH,
                ..Default::default()
            },
        )
        .unwrap();
        let out = std::env::temp_dir().join(format!("drape-corpus-garment-{}", std::process::id()));
        std::fs::create_dir_all(&out).unwrap();
        let (obj, labels) = cloth_sim::garment::io::export(&g, &out).unwrap();
        put(dir, "labels", "garment.obj", &std::fs::read(&obj).unwrap());
        put(
            dir,
            "labels",
            "shorts.labels.json",
            &std::fs::read(&labels).unwrap(),
        );
        std::fs::remove_dir_all(&out).unwrap();
    }

    /// A real drape's PLY, as a shard's `drape.ply` attachment holds it.
    fn meshes(dir: &Path) {
        let g = cloth_sim::garment::template(
            "towel",
            cloth_sim::Size::M,
            cloth_sim::garment::MAX_EDGE_LENGTH,
        )
        .unwrap();
        let cfg = cloth_sim::DrapeConfig {
            max_steps: 5,
            ..Default::default()
        };
        let d = cloth_sim::drape(&g, 1, &cloth_sim::Gripper::default_two_finger(), &cfg).unwrap();
        assert_eq!(d.vertices.len(), super::PLY_VERTICES);
        let mut ply = Vec::new();
        d.write_ply_to(&mut ply).unwrap();
        put(dir, "ply", "towel.ply", &ply);
    }

    pub fn write(dir: &Path) {
        meshes(dir);
        images(dir);
        recordings(dir);
        texts(dir);
        trained(dir);
    }
}
