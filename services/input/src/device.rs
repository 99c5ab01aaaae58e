//! The Linux evdev side of a real wheel: finding and opening the device, listing the
//! devices, and reading its events without blocking. The mapping of the values is in
//! [`crate::wheel`]; this module only moves events from the kernel to it.
//!
//! Uses the pure-Rust `evdev` crate (ioctls on `/dev/input/event*`), no libudev.

use std::fmt::Write as _;
use std::io::ErrorKind;
use std::path::{Path, PathBuf};

use evdev::{Device, EventType};

use crate::wheel::WheelInput;

/// The directory the kernel puts the evdev nodes in.
pub const INPUT_DIR: &str = "/dev/input";

/// One absolute axis of a device, as the kernel reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AxisInfo {
    /// The evdev code.
    pub code: u16,
    /// Current raw value.
    pub value: i32,
    /// The range the driver declares.
    pub minimum: i32,
    /// The range the driver declares.
    pub maximum: i32,
}

/// An input device found under [`INPUT_DIR`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DeviceInfo {
    /// Its node, `/dev/input/eventN`.
    pub path: PathBuf,
    /// The name the driver gives it.
    pub name: String,
    /// Its absolute axes.
    pub axes: Vec<AxisInfo>,
}

/// The devices that could not be used, and why: a wheel that is missing or cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum DeviceError {
    /// No device matches `input.wheel.device`.
    #[error("no input device matches input.wheel.device = {spec:?}: {found}")]
    NotFound {
        /// The configured path or name.
        spec: String,
        /// What was found instead (a list, or why none).
        found: String,
    },
    /// The device node exists but cannot be opened (permissions, not an evdev node).
    #[error(
        "cannot open the input device {path} (input.wheel.device = {spec:?}): {source}; {found}"
    )]
    Open {
        /// The configured path or name.
        spec: String,
        /// The node.
        path: String,
        /// The error.
        source: std::io::Error,
        /// The devices found.
        found: String,
    },
}

/// The devices under `dir` (normally [`INPUT_DIR`]); `Err` when the directory itself
/// cannot be read (it does not exist on a machine without input devices).
pub fn list_devices_in(dir: &Path) -> std::io::Result<Vec<DeviceInfo>> {
    let mut devices = Vec::new();
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|entry| entry.ok().map(|entry| entry.path()))
        .filter(|path| {
            path.file_name()
                .and_then(|name| name.to_str())
                .is_some_and(|name| name.starts_with("event"))
        })
        .collect();
    paths.sort();
    for path in paths {
        if let Ok(device) = Device::open(&path) {
            devices.push(describe(&path, &device));
        }
    }
    Ok(devices)
}

fn describe(path: &Path, device: &Device) -> DeviceInfo {
    let axes = device
        .get_absinfo()
        .map(|axes| {
            axes.map(|(code, info)| AxisInfo {
                code: code.0,
                value: info.value(),
                minimum: info.minimum(),
                maximum: info.maximum(),
            })
            .collect()
        })
        .unwrap_or_default();
    DeviceInfo {
        path: path.to_path_buf(),
        name: device.name().unwrap_or("(no name)").to_string(),
        axes,
    }
}

/// A human-readable list of the devices under `dir`, one per line, or why there are none.
pub fn describe_devices_in(dir: &Path) -> String {
    match list_devices_in(dir) {
        Err(err) => format!(
            "no input devices on this machine: cannot read {} ({err}); plug the wheel in, \
             or see docs/wheel.md",
            dir.display()
        ),
        Ok(devices) if devices.is_empty() => format!(
            "no readable input device under {} (not plugged in, or no permission: see \
             docs/wheel.md for the udev rule)",
            dir.display()
        ),
        Ok(devices) => {
            let mut text = String::from("devices found:");
            for device in &devices {
                let _ = write!(
                    text,
                    "\n  {}  {:?}  ({} absolute axes)",
                    device.path.display(),
                    device.name,
                    device.axes.len()
                );
            }
            text
        }
    }
}

/// Open the device `spec` names (a path, or a case-insensitive part of the name) under
/// `dir`, without blocking reads.
pub fn open_in(dir: &Path, spec: &str) -> Result<(PathBuf, Device), DeviceError> {
    let spec_trimmed = spec.trim();
    let path = if spec_trimmed.starts_with('/') {
        PathBuf::from(spec_trimmed)
    } else {
        let wanted = spec_trimmed.to_lowercase();
        let found = list_devices_in(dir).unwrap_or_default();
        match found
            .iter()
            .find(|device| device.name.to_lowercase().contains(&wanted))
        {
            Some(device) => device.path.clone(),
            None => {
                return Err(DeviceError::NotFound {
                    spec: spec.to_string(),
                    found: describe_devices_in(dir),
                })
            }
        }
    };
    let opened = Device::open(&path).and_then(|device| {
        device.set_nonblocking(true)?;
        Ok(device)
    });
    match opened {
        Ok(device) => Ok((path, device)),
        Err(source) if source.kind() == ErrorKind::NotFound => Err(DeviceError::NotFound {
            spec: spec.to_string(),
            found: describe_devices_in(dir),
        }),
        Err(source) => Err(DeviceError::Open {
            spec: spec.to_string(),
            path: path.display().to_string(),
            source,
            found: describe_devices_in(dir),
        }),
    }
}

/// What one non-blocking read found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadOutcome {
    /// `events` events were read (0: none were waiting).
    Events(usize),
    /// The device is gone (unplugged) or cannot be read any more.
    Lost,
}

/// A wheel device opened for the 20 ms loop.
pub struct WheelDevice {
    device: Device,
    path: PathBuf,
}

impl WheelDevice {
    /// Open `spec` under [`INPUT_DIR`].
    pub fn open(spec: &str) -> Result<Self, DeviceError> {
        let (path, device) = open_in(Path::new(INPUT_DIR), spec)?;
        Ok(Self { device, path })
    }

    /// The node opened.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The device's name.
    pub fn name(&self) -> &str {
        self.device.name().unwrap_or("(no name)")
    }

    /// Its absolute axes now (for the start-up state and `--show-axes`).
    pub fn axes(&self) -> Vec<AxisInfo> {
        describe(&self.path, &self.device).axes
    }

    /// Give `wheel` the current value of every axis (at start, before the first events).
    pub fn load_state(&self, wheel: &mut WheelInput) {
        for axis in self.axes() {
            wheel.axis_event(axis.code, axis.value);
        }
    }

    /// Read every waiting event into `wheel` (and `on_event` for each, for tools), without
    /// blocking. The event buffer is the evdev crate's, reused from call to call.
    pub fn read(
        &mut self,
        wheel: &mut WheelInput,
        mut on_event: impl FnMut(EventType, u16, i32),
    ) -> ReadOutcome {
        match self.device.fetch_events() {
            Ok(events) => {
                let mut count = 0;
                for event in events {
                    let (kind, code, value) = (event.event_type(), event.code(), event.value());
                    if kind == EventType::ABSOLUTE {
                        wheel.axis_event(code, value);
                    } else if kind == EventType::KEY {
                        wheel.key_event(code, value);
                    }
                    on_event(kind, code, value);
                    count += 1;
                }
                ReadOutcome::Events(count)
            }
            Err(err) if err.kind() == ErrorKind::WouldBlock => ReadOutcome::Events(0),
            Err(err) if err.kind() == ErrorKind::Interrupted => ReadOutcome::Events(0),
            Err(_) => ReadOutcome::Lost,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_input_directory_is_a_clear_error_naming_the_device() {
        // No /dev/input on a machine without input devices (this one, CI): the same path
        // is taken with a directory that surely does not exist.
        let dir = Path::new("/nonexistent/efds-test/dev/input");
        assert!(list_devices_in(dir).is_err());
        let err = open_in(dir, "G29")
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(err.contains("input.wheel.device = \"G29\""), "{err}");
        assert!(err.contains("no input devices on this machine"), "{err}");
        assert!(err.contains("/nonexistent/efds-test/dev/input"), "{err}");
        // A path that does not exist: the same kind of message, naming the path.
        let err = open_in(dir, "/nonexistent/efds-test/dev/input/event7")
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(
            err.contains("/nonexistent/efds-test/dev/input/event7"),
            "{err}"
        );
        assert!(err.contains("no input device matches"), "{err}");
    }

    #[test]
    fn a_directory_without_devices_says_so_and_a_non_evdev_file_is_refused() {
        let dir = std::env::temp_dir().join(format!("efds-input-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).ok();
        // A regular file named like a node: not an evdev device, skipped in the list.
        let fake = dir.join("event0");
        std::fs::write(&fake, b"not a device").ok();
        let text = describe_devices_in(&dir);
        assert!(text.contains("no readable input device"), "{text}");
        let err = open_in(&dir, "wheel")
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(
            err.contains("no input device matches input.wheel.device = \"wheel\""),
            "{err}"
        );
        // Opening it by path: an open error naming the node.
        let spec = fake.display().to_string();
        let err = open_in(&dir, &spec)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(
            err.contains("cannot open the input device") && err.contains(&spec),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
