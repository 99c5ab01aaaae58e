//! The force-feedback side of a real wheel: one constant-force effect uploaded to the evdev
//! device with `EVIOCSFF` and updated with every step's level, the [`WheelForceSink`] of the
//! input process's haptics loop. The effect's bytes are [`crate::force_feedback`]'s, written
//! from the kernel header and tested byte for byte; this module only hands them to the
//! kernel. What the force is, is decided in [`crate::haptics`].
//!
//! Safety on the way out: dropping the sink sets the level to 0, stops and erases the
//! effect; and the kernel erases every effect a file handle uploaded when the handle is
//! closed (`evdev_flush` → `input_ff_flush`), so a crashed or killed input process leaves
//! the wheel limp, not pushing.

use std::fs::{File, OpenOptions};
use std::io::Write as _;
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};

use evdev::{Device, FFEffectCode};

use crate::force_feedback::{
    ff_event_bytes, FfEffect, FfKind, EVIOCRMFF, EVIOCSFF, FF_AUTOCENTER, FF_GAIN,
};
use crate::haptics::{WheelForce, WheelForceSink};

/// Why a wheel cannot take force feedback.
#[derive(Debug, thiserror::Error)]
pub enum ForceFeedbackError {
    /// The node cannot be opened for writing (force feedback needs write access).
    #[error(
        "cannot open {path} for force feedback (read and write): {source}; the simulator's \
         user needs write access to the wheel's event node (docs/wheel.md §2)"
    )]
    Open {
        /// The node.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The device has no constant-force effect.
    #[error(
        "the device {path} ({name:?}) has no constant-force effect (FF_CONSTANT): it cannot \
         take force feedback; set input.haptics.output = \"record\" or enabled = false"
    )]
    NoConstantForce {
        /// The node.
        path: PathBuf,
        /// The name the driver gives it.
        name: String,
    },
    /// The kernel refused the effect or the event that plays it.
    #[error("the wheel {path} refused the force-feedback effect ({what}): {source}")]
    Refused {
        /// The node.
        path: PathBuf,
        /// What was asked.
        what: &'static str,
        /// The error.
        source: std::io::Error,
    },
}

/// A wheel's constant-force effect, playing.
#[derive(Debug)]
pub struct EvdevForceSink {
    file: File,
    path: PathBuf,
    effect_id: i16,
}

impl EvdevForceSink {
    /// Open the wheel at `path` for force feedback: check that it has a constant-force
    /// effect, switch its own centring spring off, set its gain to full (EFDS's gain is
    /// `[input.haptics] gain`), upload a constant effect of level 0 and play it.
    pub fn open(path: &Path) -> Result<Self, ForceFeedbackError> {
        let device = Device::open(path).map_err(|source| ForceFeedbackError::Open {
            path: path.to_path_buf(),
            source,
        })?;
        if !device
            .supported_ff()
            .is_some_and(|ff| ff.contains(FFEffectCode::FF_CONSTANT))
        {
            return Err(ForceFeedbackError::NoConstantForce {
                path: path.to_path_buf(),
                name: device.name().unwrap_or("").to_string(),
            });
        }
        drop(device);
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .open(path)
            .map_err(|source| ForceFeedbackError::Open {
                path: path.to_path_buf(),
                source,
            })?;
        let mut sink = Self {
            file,
            path: path.to_path_buf(),
            effect_id: -1,
        };
        sink.send_event(FF_AUTOCENTER, 0, "autocentre off")?;
        sink.send_event(FF_GAIN, 0xFFFF, "gain")?;
        sink.effect_id = sink
            .upload(0)
            .map_err(|source| sink.refused("upload", source))?;
        let id = sink.effect_id as u16;
        sink.send_event(id, 1, "play")?;
        Ok(sink)
    }

    /// The node.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn refused(&self, what: &'static str, source: std::io::Error) -> ForceFeedbackError {
        ForceFeedbackError::Refused {
            path: self.path.clone(),
            what,
            source,
        }
    }

    fn send_event(
        &mut self,
        code: u16,
        value: i32,
        what: &'static str,
    ) -> Result<(), ForceFeedbackError> {
        self.file
            .write_all(&ff_event_bytes(code, value))
            .map_err(|source| self.refused(what, source))
    }

    /// Upload (id −1) or update the constant effect with `level`; the effect's id.
    #[allow(unsafe_code)]
    fn upload(&mut self, level: i16) -> std::io::Result<i16> {
        let mut bytes = FfEffect {
            id: self.effect_id,
            length_ms: 0,
            kind: FfKind::Constant { level },
        }
        .to_bytes();
        // SAFETY: EVIOCSFF reads a `struct ff_effect` (48 bytes, 8-aligned: FfEffectBytes) and
        // writes back its `id`; the buffer lives across the call.
        let rc = unsafe {
            libc::ioctl(
                self.file.as_raw_fd(),
                EVIOCSFF as libc::Ioctl,
                bytes.0.as_mut_ptr(),
            )
        };
        if rc < 0 {
            return Err(std::io::Error::last_os_error());
        }
        let id_at = crate::force_feedback::offset::ID;
        Ok(i16::from_ne_bytes([bytes.0[id_at], bytes.0[id_at + 1]]))
    }
}

impl WheelForceSink for EvdevForceSink {
    fn apply(&mut self, force: &WheelForce) -> std::io::Result<()> {
        self.upload(force.level).map(|_| ())
    }
}

impl Drop for EvdevForceSink {
    #[allow(unsafe_code)]
    fn drop(&mut self) {
        if self.effect_id < 0 {
            return;
        }
        // Best effort on the way out; the kernel erases the effect on close anyway.
        let _ = self.upload(0);
        let _ = self
            .file
            .write_all(&ff_event_bytes(self.effect_id as u16, 0));
        // SAFETY: EVIOCRMFF takes the effect id by value.
        let _ = unsafe {
            libc::ioctl(
                self.file.as_raw_fd(),
                EVIOCRMFF as libc::Ioctl,
                libc::c_int::from(self.effect_id),
            )
        };
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// This machine has no wheel and no uinput: what can be checked is that a node that is
    /// not a force-feedback device is refused by name, never half-opened.
    #[test]
    fn a_node_that_is_no_input_device_is_refused_by_name() {
        let dir = std::env::temp_dir().join(format!("efds-ff-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("event0");
        std::fs::write(&path, b"not a device").unwrap();
        let err = EvdevForceSink::open(&path).unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, ForceFeedbackError::Open { .. }), "{text}");
        assert!(
            text.contains("event0") && text.contains("write access"),
            "{text}"
        );
        let missing = EvdevForceSink::open(&dir.join("event9")).unwrap_err();
        assert!(missing.to_string().contains("event9"), "{missing}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
