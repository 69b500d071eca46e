//! Raw decoding with rawler, with decoder panics contained.
//!
//! rawler panics on some malformed files (truncated NEF bit pumps, IIQ slice indices inside
//! rayon workers, unimplemented X3F metadata). Every call into it goes through
//! [`contain_panics`]: `catch_unwind` turns a panic into [`RawError::DecoderPanic`], and a
//! quiet panic hook is installed while any decode is running so users do not see a
//! backtrace per bad file. The hook swap is reference-counted under a global mutex, so
//! decodes on several threads neither serialise nor restore the hook too early.

use std::panic::{AssertUnwindSafe, PanicHookInfo};
use std::path::Path;
use std::sync::{Arc, Mutex};

use rawler::decoders::{Decoder, RawDecodeParams, RawMetadata as RawlerMetadata, WellKnownIFD};
use rawler::rawsource::RawSource;
use rawler::RawImage;

use super::RawError;

type PanicHook = Box<dyn Fn(&PanicHookInfo<'_>) + Sync + Send + 'static>;

/// Number of decodes running, and the hook to restore when the last one ends.
struct QuietHook {
    active: usize,
    saved: Option<PanicHook>,
}

static QUIET_HOOK: Mutex<QuietHook> = Mutex::new(QuietHook {
    active: 0,
    saved: None,
});

/// Restores the saved panic hook when the last running decode ends (also on unwind).
struct QuietGuard;

impl QuietGuard {
    fn enter() -> Self {
        let mut state = QUIET_HOOK.lock().unwrap_or_else(|e| e.into_inner());
        if state.active == 0 {
            state.saved = Some(std::panic::take_hook());
            std::panic::set_hook(Box::new(|_| {}));
        }
        state.active += 1;
        QuietGuard
    }
}

impl Drop for QuietGuard {
    fn drop(&mut self) {
        let mut state = QUIET_HOOK.lock().unwrap_or_else(|e| e.into_inner());
        state.active -= 1;
        if state.active == 0 {
            if let Some(hook) = state.saved.take() {
                std::panic::set_hook(hook);
            }
        }
    }
}

/// Runs `decode` (a call into a raw decoder), turning a panic into
/// [`RawError::DecoderPanic`] naming `path`, with panic messages silenced meanwhile.
pub fn contain_panics<T>(path: &Path, decode: impl FnOnce() -> Result<T, RawError>) -> Result<T, RawError> {
    let result = {
        let _quiet = QuietGuard::enter();
        std::panic::catch_unwind(AssertUnwindSafe(decode))
    };
    result.unwrap_or_else(|payload| {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".to_string());
        Err(RawError::DecoderPanic {
            path: path.to_path_buf(),
            message,
        })
    })
}

/// A file opened by rawler: the source bytes and the decoder chosen for them.
pub struct OpenRaw {
    source: RawSource,
    decoder: Box<dyn Decoder>,
}

impl OpenRaw {
    /// rawler's name for the container format (e.g. `"CR2"`, `"DNG"`).
    pub fn format(&self) -> String {
        format!("{:?}", self.decoder.format_hint())
    }

    /// rawler's generalised metadata (EXIF and maker notes).
    pub fn metadata(&self, path: &Path) -> Result<RawlerMetadata, RawError> {
        contain_panics(path, || {
            self.decoder
                .raw_metadata(&self.source, &RawDecodeParams::default())
                .map_err(|e| RawError::Decode {
                    path: path.to_path_buf(),
                    message: e.to_string(),
                })
        })
    }

    /// The raw image. With `dummy`, only its layout and levels (no pixel data).
    pub fn image(&self, path: &Path, dummy: bool) -> Result<RawImage, RawError> {
        contain_panics(path, || {
            self.decoder
                .raw_image(&self.source, &RawDecodeParams::default(), dummy)
                .map_err(|e| RawError::Decode {
                    path: path.to_path_buf(),
                    message: e.to_string(),
                })
        })
    }

    /// Whether the file's raw IFD (DNG) holds tag `tag`; `None` when the format has no such IFD.
    pub fn raw_ifd_has_tag(&self, path: &Path, tag: u16) -> Option<bool> {
        contain_panics(path, || {
            Ok(self
                .decoder
                .ifd(WellKnownIFD::Raw)
                .ok()
                .flatten()
                .map(|ifd| ifd.entries().contains_key(&tag)))
        })
        .ok()
        .flatten()
    }
}

/// Opens `bytes` (read from `path`) with rawler; an unknown format is
/// [`RawError::UnsupportedFormat`].
pub fn open_raw(path: &Path, bytes: Arc<Vec<u8>>) -> Result<OpenRaw, RawError> {
    let source = RawSource::new_from_shared_vec(bytes).with_path(path);
    let decoder = contain_panics(path, || {
        rawler::get_decoder(&source).map_err(|e| RawError::UnsupportedFormat {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })
    })?;
    Ok(OpenRaw { source, decoder })
}

#[cfg(test)]
mod tests {
    use super::*;

    // One test, so no other test's decode holds the quiet hook while the state is checked.
    #[test]
    fn panics_become_errors_and_the_hook_is_restored() {
        let path = Path::new("bad.nef");
        let r: Result<(), RawError> = contain_panics(path, || panic!("Can't refill bitpump"));
        match r {
            Err(RawError::DecoderPanic { message, .. }) => assert_eq!(message, "Can't refill bitpump"),
            other => panic!("expected DecoderPanic, got {other:?}"),
        }
        // rawler's IIQ decoder panics inside a rayon worker; the panic reaches the caller.
        let r: Result<(), RawError> = contain_panics(Path::new("x.iiq"), || {
            rayon::scope(|s| s.spawn(|_| panic!("slice index out of range")));
            Ok(())
        });
        assert!(matches!(r, Err(RawError::DecoderPanic { .. })));
        let state = QUIET_HOOK.lock().unwrap();
        assert_eq!(state.active, 0);
        assert!(state.saved.is_none());
    }
}
