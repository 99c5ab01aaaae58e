//! The CPU wake-up latency request: `/dev/cpu_dma_latency`, the kernel's PM QoS limit on
//! how long an idle CPU may take to wake (what `cyclictest` holds at 0 by default).
//!
//! While a [`CpuLatencyRequest`] is held, the cpuidle governor picks only idle states that
//! wake within the limit; at 0 an idle CPU polls instead of halting, so the next tick's
//! wake-up does not first leave a deep idle state. The request lasts as long as the file
//! stays open and ends when the guard is dropped (or the process dies: the kernel drops
//! it with the file). It costs power (and, in a VM, host CPU time): an idle CPU that polls
//! is busy. It has no effect on a machine without a cpuidle driver
//! (`/sys/devices/system/cpu/cpuidle/current_driver` = `none`), whose idle CPUs always
//! halt; docs/performance.md has what it does on this project's machines.

use std::fs::File;
use std::io::{Read, Write};
use std::path::Path;

/// The kernel's PM QoS CPU latency device.
pub const CPU_DMA_LATENCY_PATH: &str = "/dev/cpu_dma_latency";

/// A held request (the open device file); dropping it ends the request.
#[derive(Debug)]
pub struct CpuLatencyRequest {
    file: File,
    requested_us: i32,
}

impl CpuLatencyRequest {
    /// Hold `latency_us` (µs, ≥ 0) on [`CPU_DMA_LATENCY_PATH`]; `None` for a negative
    /// value (the config's "leave the machine as it is") or when the OS refuses, with one
    /// warning line on stderr naming the process, what was asked and why not.
    pub fn hold(process: &str, latency_us: i32) -> Option<Self> {
        Self::hold_at(process, Path::new(CPU_DMA_LATENCY_PATH), latency_us)
    }

    /// [`Self::hold`] on another device file (tests).
    pub fn hold_at(process: &str, path: &Path, latency_us: i32) -> Option<Self> {
        if latency_us < 0 {
            return None;
        }
        let opened = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(path)
            .and_then(|mut file| {
                // The device takes the value as one native-endian s32 (or a hex string).
                file.write_all(&latency_us.to_ne_bytes())?;
                Ok(file)
            });
        match opened {
            Ok(file) => Some(Self {
                file,
                requested_us: latency_us,
            }),
            Err(err) => {
                eprintln!(
                    "warning: {process}: cannot hold the CPU wake-up latency at {latency_us} us on {} ({err}; needs root); idle CPUs may sleep deeply and wake late",
                    path.display()
                );
                None
            }
        }
    }

    /// The latency this request asks for, µs.
    pub fn requested_us(&self) -> i32 {
        self.requested_us
    }

    /// The limit in force now (the smallest of every holder's request), µs, as the
    /// device reports it; `None` if it cannot be read.
    pub fn effective_us(&mut self) -> Option<i32> {
        let mut bytes = [0u8; 4];
        self.file.read_exact(&mut bytes).ok()?;
        Some(i32::from_ne_bytes(bytes))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let path = std::env::temp_dir().join(format!("efds-pm-qos-{name}-{}", std::process::id()));
        std::fs::write(&path, b"").unwrap();
        path
    }

    #[test]
    fn the_request_is_written_as_one_native_s32() {
        let path = scratch("write");
        let request = CpuLatencyRequest::hold_at("test", &path, 25).unwrap();
        assert_eq!(request.requested_us(), 25);
        assert_eq!(std::fs::read(&path).unwrap(), 25i32.to_ne_bytes());
        drop(request);
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn a_negative_value_asks_for_nothing_and_a_missing_device_is_refused() {
        let path = scratch("off");
        assert!(CpuLatencyRequest::hold_at("test", &path, -1).is_none());
        assert!(std::fs::read(&path).unwrap().is_empty(), "nothing written");
        std::fs::remove_file(&path).unwrap();
        let missing = std::env::temp_dir().join("efds-pm-qos-no-such-dir/cpu_dma_latency");
        assert!(CpuLatencyRequest::hold_at("test", &missing, 0).is_none());
    }
}
