//! Memory the captures need, before they need it (issue 22): each capture's peak memory is
//! estimated from the headers of its files (HDRI and frame sizes; nothing is decoded), and
//! [`execute`](super::execute) runs as many captures at once as fit in a [`Budget`]. A capture
//! that does not fit even alone becomes an error row naming its estimate and the budget.
//!
//! The budget is `--max-memory`, else the tightest limit that applies to the process: its
//! cgroup's memory limit (cgroup v2 `memory.max`, v1 `memory.limit_in_bytes`, of the cgroup in
//! `/proc/self/cgroup` and its ancestors: what Slurm `--mem`, Docker and Kubernetes set; see the
//! kernel's Documentation/admin-guide/cgroup-v2.rst), the address-space limit (`ulimit -v`,
//! `RLIMIT_AS`, less what the process has already mapped), else 80 % of `MemTotal`
//! (`/proc/meminfo`). The per-pixel constants were calibrated against peak RSS measured with
//! `/usr/bin/time -v` (docs/validation/faults.md).

use std::path::Path;
use std::sync::{Condvar, Mutex};

use crate::manifest::Capture;
use crate::results::parameters::RunParameters;

// Calibrated on 2026-12-17 against `/usr/bin/time` peak RSS of single-capture runs of
// `luxcheck synth` captures (cie-clear, f32 ZIP EXR, 16-bit DNG frames; docs/validation/faults.md).
// What the code holds per pixel agrees: reading an f32 EXR holds its decoded planes (12 B) and
// the interleaved RGB (12 B); the panorama then keeps its RGB f32 (12 B); a superpixel-developed
// frame costs ~20 B per sensor site (mapped file, u16 samples, f64 RGB and luminance at a
// quarter of the sites, the rendered view, ratio map), and the explanation ~15.5 B more (its
// geometry maps and the clipped f64 RGB prediction).
/// Resident memory of the process before any capture (binary, thread pool, allocator), bytes.
pub const BASE_BYTES: u64 = 40 << 20;
/// Bytes per HDRI pixel while the HDRI is read (decoded planes and interleaved RGB, f32).
const HDRI_READ: f64 = 24.0;
/// Bytes per HDRI pixel held while its frames are checked (RGB f32).
const HDRI_HELD: f64 = 12.0;
/// Bytes per frame pixel (raw sensor site, or render pixel) while a frame is checked.
const FRAME: f64 = 20.0;
/// Extra bytes per frame pixel when the explanation runs.
const FRAME_EXPLAIN: f64 = 15.5;

/// How much memory the captures in flight may use together.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Budget {
    /// Bytes (the whole process, [`BASE_BYTES`] included).
    pub bytes: u64,
    /// Where it came from ("--max-memory 4G", "cgroup v2 memory.max of /sys/fs/cgroup/…").
    pub source: String,
}

/// Parses a size like `4G`, `512M`, `1.5GiB`, `800000K` or `1073741824` (bytes); K, M, G, T are
/// binary multiples (1024), as in Slurm's `--mem` and `ulimit`.
pub fn parse_size(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let digits = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
    let (num, unit) = t.split_at(digits);
    let value: f64 = num.parse().map_err(|_| format!("`{s}` is not a size: expected a number with an optional unit K, M, G or T (e.g. 4G)"))?;
    let shift = match unit.trim().to_ascii_uppercase().trim_end_matches("IB").trim_end_matches('B') {
        "" => 0,
        "K" => 10,
        "M" => 20,
        "G" => 30,
        "T" => 40,
        other => return Err(format!("`{s}`: unknown unit `{other}`: expected K, M, G or T (e.g. 4G)")),
    };
    let bytes = value * (1u64 << shift) as f64;
    if !(bytes >= 1.0 && bytes < u64::MAX as f64) {
        return Err(format!("`{s}` is not a usable memory size: expected at least 1 byte"));
    }
    Ok(bytes as u64)
}

/// Formats bytes as MiB/GiB for messages.
pub fn show(bytes: u64) -> String {
    if bytes >= 1 << 30 {
        format!("{:.2} GiB", bytes as f64 / (1u64 << 30) as f64)
    } else {
        format!("{} MiB", bytes >> 20)
    }
}

/// The budget: `max_memory` when given, else the tightest of the process's limits (see the
/// module doc).
pub fn budget(max_memory: Option<u64>) -> Budget {
    if let Some(bytes) = max_memory {
        return Budget { bytes, source: format!("--max-memory {}", show(bytes)) };
    }
    let mut limits: Vec<Budget> = Vec::new();
    limits.extend(cgroup_limit());
    limits.extend(address_space_limit());
    if let Some(total) = meminfo_kib("MemTotal:") {
        limits.push(Budget { bytes: total * 1024 / 10 * 8, source: "80 % of physical memory (/proc/meminfo MemTotal)".into() });
    }
    limits.into_iter().min_by_key(|b| b.bytes).unwrap_or(Budget { bytes: u64::MAX, source: "no memory limit found".into() })
}

/// The smallest memory limit of the process's cgroup and its ancestors (v2 `memory.max`, v1
/// `memory.limit_in_bytes`); `None` when none is set ("max", or v1's page-rounded i64::MAX).
fn cgroup_limit() -> Option<Budget> {
    let text = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    let mut best: Option<Budget> = None;
    for line in text.lines() {
        let mut parts = line.splitn(3, ':');
        let (_, controllers, path) = (parts.next()?, parts.next()?, parts.next()?);
        let (root, file, version) = match controllers {
            "" => ("/sys/fs/cgroup", "memory.max", "v2"),
            c if c.split(',').any(|x| x == "memory") => ("/sys/fs/cgroup/memory", "memory.limit_in_bytes", "v1"),
            _ => continue,
        };
        let mut dir = Path::new(root).join(path.trim_start_matches('/'));
        loop {
            let f = dir.join(file);
            if let Some(bytes) = std::fs::read_to_string(&f).ok().and_then(|v| v.trim().parse::<u64>().ok()).filter(|&b| b < (1u64 << 62)) {
                if best.as_ref().is_none_or(|b| bytes < b.bytes) {
                    best = Some(Budget { bytes, source: format!("cgroup {version} {}", f.display()) });
                }
            }
            if dir == Path::new(root) || !dir.pop() {
                break;
            }
        }
    }
    best
}

/// Address space glibc's malloc may reserve per thread (one arena, `HEAP_MAX_SIZE` = 64 MiB
/// on 64-bit) plus the thread's stack (2 MiB, Rust's default).
const THREAD_RESERVE: u64 = 66 << 20;

/// `RLIMIT_AS` (`ulimit -v`), when set, less the address space already mapped (`VmSize`) and
/// what the run's threads may reserve without using it (arenas, stacks): an address-space
/// limit counts reservations, which resident memory does not.
fn address_space_limit() -> Option<Budget> {
    let mut lim = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
    // SAFETY: getrlimit writes the limit into the struct we own; no other memory is touched.
    if unsafe { libc::getrlimit(libc::RLIMIT_AS, &mut lim) } != 0 || lim.rlim_cur == libc::RLIM_INFINITY {
        return None;
    }
    let mapped = status_kib("VmSize:").unwrap_or(0) * 1024;
    // The pool's threads, one capture worker per pool thread, and the main thread.
    let threads = 2 * rayon::current_num_threads() as u64 + 1;
    let reserved = threads * THREAD_RESERVE;
    // The budget counts the process's base (BASE_BYTES) in: add back what is mapped of it.
    let bytes = (lim.rlim_cur as u64).saturating_sub(mapped + reserved) + BASE_BYTES.min(mapped);
    Some(Budget { bytes, source: format!("the address-space limit: ulimit -v {} KiB, less {} mapped and {} that {threads} threads' stacks and allocator arenas may reserve", lim.rlim_cur / 1024, show(mapped), show(reserved)) })
}

fn status_kib(key: &str) -> Option<u64> {
    kib_field(&std::fs::read_to_string("/proc/self/status").ok()?, key)
}

fn meminfo_kib(key: &str) -> Option<u64> {
    kib_field(&std::fs::read_to_string("/proc/meminfo").ok()?, key)
}

fn kib_field(text: &str, key: &str) -> Option<u64> {
    text.lines().find_map(|l| l.strip_prefix(key)).and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

/// A capture's estimated peak memory, from its files' headers.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Bytes above [`BASE_BYTES`].
    pub bytes: u64,
    /// What it was estimated from ("HDRI 8192×4096, largest frame 6000×4000, explanation on").
    pub what: String,
}

/// The peak memory of checking `capture` with `params`: the larger of reading the HDRI and of
/// holding it while its largest frame is checked (frames are checked one at a time). `None`
/// when a header cannot be read: the check itself then reports that file's error.
pub fn estimate(capture: &Capture, params: &RunParameters) -> Option<Estimate> {
    let spec = &capture.spec;
    let (hw, hh) = match (&spec.hdri, &spec.bracket) {
        (Some(p), _) => image_size(p)?,
        (None, Some(b)) => {
            // A bracket is merged from all its frames at once.
            let (w, h) = frame_size(b.frames.first()?)?;
            (w, h * b.frames.len() as u64)
        }
        (None, None) => return None,
    };
    let mut largest = (0, 0);
    for f in &spec.frames {
        let (w, h) = frame_size(f.file())?;
        if w * h > largest.0 * largest.1 {
            largest = (w, h);
        }
    }
    let (hdri, frame) = ((hw * hh) as f64, (largest.0 * largest.1) as f64);
    let per_frame = FRAME + if params.explain { FRAME_EXPLAIN } else { 0.0 };
    let bytes = (hdri * HDRI_READ).max(hdri * HDRI_HELD + frame * per_frame) as u64;
    let what = format!("HDRI {hw}×{hh}, largest frame {}×{}, explanation {}", largest.0, largest.1, if params.explain { "on" } else { "off" });
    Some(Estimate { bytes, what })
}

/// Width and height of an image file from its header: OpenEXR (largest layer), Radiance, TIFF,
/// PNG, JPEG.
fn image_size(path: &Path) -> Option<(u64, u64)> {
    use crate::image::FileFormat;
    match crate::image::sniff_file(path).ok()?? {
        FileFormat::OpenExr => {
            let meta = ::exr::meta::MetaData::read_from_file(path, false).ok()?;
            meta.headers.iter().map(|h| (h.layer_size.x() as u64, h.layer_size.y() as u64)).max_by_key(|(w, h)| w * h)
        }
        FileFormat::Radiance => radiance_size(path),
        _ => image::ImageReader::open(path).ok()?.with_guessed_format().ok()?.into_dimensions().ok().map(|(w, h)| (w as u64, h as u64)),
    }
}

/// The resolution line of a Radiance header (`-Y H +X W`, after the blank line).
fn radiance_size(path: &Path) -> Option<(u64, u64)> {
    use std::io::Read;
    let mut head = vec![0u8; 8192];
    let n = std::fs::File::open(path).ok()?.read(&mut head).ok()?;
    let text = String::from_utf8_lossy(&head[..n]);
    let line = text.split('\n').find(|l| l.starts_with("-Y ") || l.starts_with("+Y "))?;
    let v: Vec<&str> = line.split_whitespace().collect();
    Some((v.get(3)?.parse().ok()?, v.get(1)?.parse().ok()?))
}

/// Width and height of a frame: a camera raw's sensor size from its headers (rawler without
/// decoding the pixels), else the image's header.
fn frame_size(path: &Path) -> Option<(u64, u64)> {
    let raw = crate::image::sniff_file(path).ok().flatten().is_none_or(|f| f.is_raw());
    if raw {
        let source = crate::raw::decode::map_file(path).ok()?;
        let image = crate::raw::decode::open_raw(path, &source).ok()?.image(path, &source, true).ok()?;
        return Some((image.width as u64, image.height as u64));
    }
    image_size(path)
}

/// Admits captures while their estimates fit in the budget: [`Gate::enter`] waits until the
/// captures in flight leave room (a capture always runs when none is in flight).
pub struct Gate {
    /// Bytes for the captures (the budget less [`BASE_BYTES`]).
    room: u64,
    in_use: Mutex<u64>,
    left: Condvar,
}

/// A capture admitted by a [`Gate`]; leaving (drop) frees its share.
pub struct Admitted<'a> {
    gate: &'a Gate,
    bytes: u64,
}

impl Gate {
    /// A gate for `budget`.
    pub fn new(budget: &Budget) -> Self {
        Self { room: budget.bytes.saturating_sub(BASE_BYTES), in_use: Mutex::new(0), left: Condvar::new() }
    }

    /// Whether a capture of `bytes` can ever run (alone).
    pub fn fits(&self, bytes: u64) -> bool {
        bytes <= self.room
    }

    /// Waits until `bytes` fit beside the captures in flight (or none is in flight).
    pub fn enter(&self, bytes: u64) -> Admitted<'_> {
        let mut used = self.in_use.lock().unwrap_or_else(|e| e.into_inner());
        while *used > 0 && *used + bytes > self.room {
            used = self.left.wait(used).unwrap_or_else(|e| e.into_inner());
        }
        *used += bytes;
        Admitted { gate: self, bytes }
    }
}

impl Drop for Admitted<'_> {
    fn drop(&mut self) {
        let mut used = self.gate.in_use.lock().unwrap_or_else(|e| e.into_inner());
        *used -= self.bytes;
        self.gate.left.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_binary_units_and_bad_ones_name_the_value() {
        assert_eq!(parse_size("4G"), Ok(4 << 30));
        assert_eq!(parse_size("512M"), Ok(512 << 20));
        assert_eq!(parse_size("1.5GiB"), Ok(3 << 29));
        assert_eq!(parse_size("800000K"), Ok(800_000 << 10));
        assert_eq!(parse_size("1024"), Ok(1024));
        assert!(parse_size("4X").unwrap_err().contains("`4X`"));
        assert!(parse_size("lots").unwrap_err().contains("`lots`"));
        assert!(parse_size("0").is_err());
    }

    #[test]
    fn kib_fields_of_proc_files_are_read() {
        let status = "Name:\tluxcheck\nVmSize:\t  123456 kB\nVmRSS:\t 2048 kB\n";
        assert_eq!(kib_field(status, "VmSize:"), Some(123_456));
        assert_eq!(kib_field(status, "VmRSS:"), Some(2048));
        assert_eq!(kib_field(status, "VmSwap:"), None);
    }

    #[test]
    fn gate_admits_what_fits_and_a_lone_capture_always() {
        let gate = Gate::new(&Budget { bytes: BASE_BYTES + 100, source: "test".into() });
        assert!(gate.fits(100) && !gate.fits(101));
        let a = gate.enter(60);
        assert_eq!(*gate.in_use.lock().unwrap(), 60);
        drop(a);
        let b = gate.enter(500); // alone: admitted even though larger than the room
        assert_eq!(*gate.in_use.lock().unwrap(), 500);
        drop(b);
        assert_eq!(*gate.in_use.lock().unwrap(), 0);
    }

    #[test]
    fn explicit_budget_wins_and_the_default_is_positive() {
        assert_eq!(budget(Some(4 << 30)).bytes, 4 << 30);
        let b = budget(None);
        assert!(b.bytes > BASE_BYTES, "{b:?}");
    }
}
