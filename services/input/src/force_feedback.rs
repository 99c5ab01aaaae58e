//! The Linux force-feedback interface of a wheel, as the kernel defines it
//! (`include/uapi/linux/input.h`, docs `Documentation/input/ff.rst`): the `struct ff_effect`
//! that `EVIOCSFF` uploads, the `struct input_event` that plays an effect or sets the gain,
//! and their request numbers. The layouts are written from the kernel header and tested
//! byte for byte; the code that sends them to a device is the input process's shell.

/// `EV_FF`: the force-feedback event type.
pub const EV_FF: u16 = 0x15;
/// `FF_RUMBLE`.
pub const FF_RUMBLE: u16 = 0x50;
/// `FF_PERIODIC`.
pub const FF_PERIODIC: u16 = 0x51;
/// `FF_CONSTANT`.
pub const FF_CONSTANT: u16 = 0x52;
/// `FF_SINE`: the periodic waveform.
pub const FF_SINE: u16 = 0x5a;
/// `FF_GAIN`: the device's overall gain (value 0…0xFFFF).
pub const FF_GAIN: u16 = 0x60;
/// `FF_AUTOCENTER`: the device's own centring spring (value 0…0xFFFF; 0 = off).
pub const FF_AUTOCENTER: u16 = 0x61;

/// The direction of an effect that pushes the wheel counter-clockwise for a positive level
/// (kernel: 0x4000 = "left", a quarter turn; the wheel drivers take the force along it).
pub const DIRECTION_LEFT: u16 = 0x4000;

/// What EFDS uploads: a constant force or a sine vibration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FfKind {
    /// `FF_CONSTANT` with `level` (−0x7FFF…0x7FFF, positive counter-clockwise).
    Constant {
        /// The force level.
        level: i16,
    },
    /// `FF_PERIODIC` with the `FF_SINE` waveform.
    Sine {
        /// Period, ms.
        period_ms: u16,
        /// Magnitude, 0…0x7FFF.
        magnitude: i16,
    },
}

/// One `struct ff_effect` to upload with `EVIOCSFF`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FfEffect {
    /// −1 uploads a new effect; the id the kernel gave updates that one.
    pub id: i16,
    /// `replay.length`, ms (0 = until stopped or changed).
    pub length_ms: u16,
    /// The effect.
    pub kind: FfKind,
}

/// Byte offsets in `struct ff_effect` on LP64 (x86-64, aarch64), from
/// `include/uapi/linux/input.h`; the tests check them against `repr(C)` copies of the
/// header's structs.
pub mod offset {
    /// `__u16 type`.
    pub const TYPE: usize = 0;
    /// `__s16 id`.
    pub const ID: usize = 2;
    /// `__u16 direction`.
    pub const DIRECTION: usize = 4;
    /// `struct ff_replay replay` → `__u16 length`.
    pub const REPLAY_LENGTH: usize = 10;
    /// The union `u`, aligned to 8 for the periodic effect's pointer.
    pub const UNION: usize = 16;
    /// `u.constant.level`.
    pub const CONSTANT_LEVEL: usize = UNION;
    /// `u.periodic.waveform`.
    pub const PERIODIC_WAVEFORM: usize = UNION;
    /// `u.periodic.period`.
    pub const PERIODIC_PERIOD: usize = UNION + 2;
    /// `u.periodic.magnitude`.
    pub const PERIODIC_MAGNITUDE: usize = UNION + 4;
}

/// `sizeof(struct ff_effect)` on LP64.
pub const FF_EFFECT_SIZE: usize = 48;

/// A `struct ff_effect`'s bytes, aligned as the kernel's struct (for the ioctl's pointer).
#[repr(C, align(8))]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FfEffectBytes(pub [u8; FF_EFFECT_SIZE]);

impl FfEffect {
    /// The bytes the kernel reads, in native byte order; everything not set is zero (no
    /// envelope, no trigger, no delay, no custom waveform).
    pub fn to_bytes(&self) -> FfEffectBytes {
        let mut b = [0u8; FF_EFFECT_SIZE];
        let mut put = |at: usize, bytes: [u8; 2]| b[at..at + 2].copy_from_slice(&bytes);
        put(offset::ID, self.id.to_ne_bytes());
        put(offset::DIRECTION, DIRECTION_LEFT.to_ne_bytes());
        put(offset::REPLAY_LENGTH, self.length_ms.to_ne_bytes());
        match self.kind {
            FfKind::Constant { level } => {
                put(offset::TYPE, FF_CONSTANT.to_ne_bytes());
                put(offset::CONSTANT_LEVEL, level.to_ne_bytes());
            }
            FfKind::Sine {
                period_ms,
                magnitude,
            } => {
                put(offset::TYPE, FF_PERIODIC.to_ne_bytes());
                put(offset::PERIODIC_WAVEFORM, FF_SINE.to_ne_bytes());
                put(offset::PERIODIC_PERIOD, period_ms.to_ne_bytes());
                put(offset::PERIODIC_MAGNITUDE, magnitude.to_ne_bytes());
            }
        }
        FfEffectBytes(b)
    }
}

/// `_IOC(dir, type, nr, size)` of `include/uapi/asm-generic/ioctl.h`.
const fn ioc(dir: u32, kind: u8, nr: u8, size: usize) -> u32 {
    (dir << 30) | ((size as u32) << 16) | ((kind as u32) << 8) | nr as u32
}

/// `EVIOCSFF = _IOW('E', 0x80, struct ff_effect)`: upload or update an effect.
pub const EVIOCSFF: u32 = ioc(1, b'E', 0x80, FF_EFFECT_SIZE);
/// `EVIOCRMFF = _IOW('E', 0x81, int)`: erase an effect.
pub const EVIOCRMFF: u32 = ioc(1, b'E', 0x81, 4);

/// The `struct input_event` that plays (`value` 1) or stops (0) effect `id`, or sets the
/// gain (`code` [`FF_GAIN`]): 24 bytes, the time left zero (the kernel ignores it on write).
pub fn ff_event_bytes(code: u16, value: i32) -> [u8; 24] {
    let mut bytes = [0u8; 24];
    bytes[16..18].copy_from_slice(&EV_FF.to_ne_bytes());
    bytes[18..20].copy_from_slice(&code.to_ne_bytes());
    bytes[20..24].copy_from_slice(&value.to_ne_bytes());
    bytes
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use std::mem::offset_of;

    // The header's structs, copied as `repr(C)` for their offsets.
    #[allow(dead_code)] // the fields are there for their offsets
    #[repr(C)]
    struct FfEnvelope {
        attack_length: u16,
        attack_level: u16,
        fade_length: u16,
        fade_level: u16,
    }
    #[allow(dead_code)] // the fields are there for their offsets
    #[repr(C)]
    struct FfTrigger {
        button: u16,
        interval: u16,
    }
    #[allow(dead_code)] // the fields are there for their offsets
    #[repr(C)]
    struct FfReplay {
        length: u16,
        delay: u16,
    }
    #[allow(dead_code)] // the fields are there for their offsets
    #[repr(C)]
    struct FfConstantEffect {
        level: i16,
        envelope: FfEnvelope,
    }
    #[allow(dead_code)] // the fields are there for their offsets
    #[repr(C)]
    struct FfPeriodicEffect {
        waveform: u16,
        period: u16,
        magnitude: i16,
        offset: i16,
        phase: u16,
        envelope: FfEnvelope,
        custom_len: u32,
        custom_data: *mut i16,
    }
    #[allow(dead_code)] // the fields are there for their offsets
    #[repr(C)]
    struct FfConditionEffect {
        right_saturation: u16,
        left_saturation: u16,
        right_coeff: i16,
        left_coeff: i16,
        deadband: u16,
        center: i16,
    }
    #[allow(dead_code)] // the fields are there for their offsets
    #[repr(C)]
    union FfUnion {
        constant: std::mem::ManuallyDrop<FfConstantEffect>,
        periodic: std::mem::ManuallyDrop<FfPeriodicEffect>,
        condition: std::mem::ManuallyDrop<[FfConditionEffect; 2]>,
    }
    #[allow(dead_code)] // the fields are there for their offsets
    #[repr(C)]
    struct KernelFfEffect {
        kind: u16,
        id: i16,
        direction: u16,
        trigger: FfTrigger,
        replay: FfReplay,
        u: FfUnion,
    }

    #[test]
    fn the_offsets_are_the_kernel_headers() {
        assert_eq!(std::mem::size_of::<KernelFfEffect>(), FF_EFFECT_SIZE);
        assert_eq!(offset_of!(KernelFfEffect, kind), offset::TYPE);
        assert_eq!(offset_of!(KernelFfEffect, id), offset::ID);
        assert_eq!(offset_of!(KernelFfEffect, direction), offset::DIRECTION);
        assert_eq!(
            offset_of!(KernelFfEffect, replay) + offset_of!(FfReplay, length),
            offset::REPLAY_LENGTH
        );
        assert_eq!(offset_of!(KernelFfEffect, trigger), 6);
        assert_eq!(offset_of!(KernelFfEffect, u), offset::UNION);
        assert_eq!(
            offset_of!(FfConstantEffect, level),
            offset::CONSTANT_LEVEL - offset::UNION
        );
        assert_eq!(
            offset_of!(FfPeriodicEffect, waveform),
            offset::PERIODIC_WAVEFORM - offset::UNION
        );
        assert_eq!(
            offset_of!(FfPeriodicEffect, period),
            offset::PERIODIC_PERIOD - offset::UNION
        );
        assert_eq!(
            offset_of!(FfPeriodicEffect, magnitude),
            offset::PERIODIC_MAGNITUDE - offset::UNION
        );
        // The periodic effect (its pointer last) is the union's largest member.
        assert_eq!(offset_of!(FfPeriodicEffect, custom_len), 20);
        assert_eq!(offset_of!(FfPeriodicEffect, custom_data), 24);
        assert_eq!(std::mem::size_of::<FfUnion>(), 32);
        assert_eq!(
            std::mem::align_of::<FfEffectBytes>(),
            std::mem::align_of::<KernelFfEffect>()
        );
    }

    #[test]
    fn a_constant_effect_is_the_bytes_the_kernel_expects() {
        let effect = FfEffect {
            id: -1,
            length_ms: 0,
            kind: FfKind::Constant { level: -1234 },
        };
        let mut expected = [0u8; 48];
        expected[0..2].copy_from_slice(&0x52u16.to_ne_bytes()); // FF_CONSTANT
        expected[2..4].copy_from_slice(&(-1i16).to_ne_bytes()); // a new effect
        expected[4..6].copy_from_slice(&0x4000u16.to_ne_bytes()); // direction
        expected[16..18].copy_from_slice(&(-1234i16).to_ne_bytes()); // level
        assert_eq!(effect.to_bytes().0, expected);
    }

    #[test]
    fn a_sine_effect_is_the_bytes_the_kernel_expects() {
        let effect = FfEffect {
            id: 3,
            length_ms: 1000,
            kind: FfKind::Sine {
                period_ms: 33,
                magnitude: 0x2000,
            },
        };
        let mut expected = [0u8; 48];
        expected[0..2].copy_from_slice(&0x51u16.to_ne_bytes()); // FF_PERIODIC
        expected[2..4].copy_from_slice(&3i16.to_ne_bytes());
        expected[4..6].copy_from_slice(&0x4000u16.to_ne_bytes());
        expected[10..12].copy_from_slice(&1000u16.to_ne_bytes()); // replay.length
        expected[16..18].copy_from_slice(&0x5au16.to_ne_bytes()); // FF_SINE
        expected[18..20].copy_from_slice(&33u16.to_ne_bytes()); // period
        expected[20..22].copy_from_slice(&0x2000i16.to_ne_bytes()); // magnitude
        assert_eq!(effect.to_bytes().0, expected);
    }

    #[test]
    fn request_numbers_and_events_are_the_kernels() {
        // _IOW('E', 0x80, struct ff_effect): dir 1 (write) << 30 | 48 << 16 | 'E' << 8 | 0x80.
        assert_eq!(EVIOCSFF, 0x4030_4580);
        // _IOW('E', 0x81, int).
        assert_eq!(EVIOCRMFF, 0x4004_4581);
        // struct input_event on LP64: struct timeval (16 bytes), __u16 type, __u16 code,
        // __s32 value.
        let play = ff_event_bytes(7, 1);
        assert_eq!(&play[..16], &[0u8; 16]);
        assert_eq!(u16::from_ne_bytes([play[16], play[17]]), 0x15);
        assert_eq!(u16::from_ne_bytes([play[18], play[19]]), 7);
        assert_eq!(
            i32::from_ne_bytes([play[20], play[21], play[22], play[23]]),
            1
        );
    }
}
