//! `uavcan.equipment.actuator.ArrayCommand`: setpoints for servos (a rudder)
//! and other actuators (spec §2.1 table).
//!
//! ```text
//!  ArrayCommand  msg 1010  Command[<=15] commands   (last field: no length)
//!  Command                 uint8   actuator_id
//!                          uint8   command_type     UNITLESS 0 ([-1, 1]), POSITION 1
//!                                                   (m or rad), FORCE 2 (N or N m),
//!                                                   SPEED 3 (m/s or rad/s), PWM 4 (us)
//!                          float16 command_value    = 4 bytes per command
//! ```

use arrayvec::ArrayVec;

use crate::dronecan::dsdl::{read_array, write_array, BitReader, BitWriter, DataType, DsdlError};
use crate::dronecan::id::TransferKind;

/// Most commands in one ArrayCommand.
pub const MAX_COMMANDS: usize = 15;

/// One actuator setpoint.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// Which actuator.
    pub actuator_id: u8,
    /// How to read `command_value` (the `COMMAND_TYPE_*` constants).
    pub command_type: u8,
    /// The setpoint (float16 on the wire).
    pub command_value: f32,
}

impl Command {
    /// Unitless, in [-1, 1].
    pub const COMMAND_TYPE_UNITLESS: u8 = 0;
    /// Position, m or rad.
    pub const COMMAND_TYPE_POSITION: u8 = 1;
    /// Force, N or N m.
    pub const COMMAND_TYPE_FORCE: u8 = 2;
    /// Speed, m/s or rad/s.
    pub const COMMAND_TYPE_SPEED: u8 = 3;
    /// PWM pulse width, microseconds.
    pub const COMMAND_TYPE_PWM: u8 = 4;
}

/// `uavcan.equipment.actuator.ArrayCommand`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ArrayCommand {
    /// The setpoints.
    pub commands: ArrayVec<Command, MAX_COMMANDS>,
}

impl DataType for ArrayCommand {
    const NAME: &'static str = "uavcan.equipment.actuator.ArrayCommand";
    const KIND: TransferKind = TransferKind::Message;
    const TYPE_ID: u16 = 1010;
    const SIGNATURE: u64 = 0xD8A7_4862_38EC_3AF3;
    const MAX_BYTES: usize = MAX_COMMANDS * 4;

    fn encode_bits(&self, w: &mut BitWriter<'_>, tao: bool) -> Result<(), DsdlError> {
        write_array(w, &self.commands, MAX_COMMANDS, 32, tao, |w, c, _| {
            w.write_unsigned(u64::from(c.actuator_id), 8)?;
            w.write_unsigned(u64::from(c.command_type), 8)?;
            w.write_f16(c.command_value)
        })
    }

    fn decode_bits(r: &mut BitReader<'_>, tao: bool) -> Result<Self, DsdlError> {
        let mut commands = ArrayVec::new();
        read_array(r, MAX_COMMANDS, 32, tao, "commands", |r, _| {
            commands.push(Command {
                actuator_id: r.read_unsigned(8, "actuator_id")? as u8,
                command_type: r.read_unsigned(8, "command_type")? as u8,
                command_value: r.read_f16("command_value")?,
            });
            Ok(())
        })?;
        Ok(ArrayCommand { commands })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dronecan::dsdl::f32_from_f16_bits;
    use proptest::prelude::*;

    #[test]
    fn layout() {
        let mut a = ArrayCommand::default();
        a.commands.push(Command {
            actuator_id: 3,
            command_type: Command::COMMAND_TYPE_POSITION,
            command_value: -0.5,
        });
        let mut buf = [0u8; ArrayCommand::MAX_BYTES];
        let n = a.encode(&mut buf).unwrap();
        // -0.5 is binary16 0xB800, little-endian.
        assert_eq!(&buf[..n], &[3, 1, 0x00, 0xB8]);
        assert_eq!(ArrayCommand::decode(&buf[..n]).unwrap(), a);
        assert!(ArrayCommand::decode(&buf[..3]).is_err());
    }

    proptest! {
        #![proptest_config(ProptestConfig {
            rng_seed: proptest::test_runner::RngSeed::Fixed(1010),
            ..ProptestConfig::default()
        })]
        #[test]
        fn round_trip(cmds in proptest::collection::vec((any::<u8>(), 0u8..5, any::<u16>()), 0..=15)) {
            let mut a = ArrayCommand::default();
            for (id, ty, h) in cmds {
                let v = f32_from_f16_bits(h);
                let v = if v.is_nan() { 0.0 } else { v };
                a.commands.push(Command { actuator_id: id, command_type: ty, command_value: v });
            }
            let mut buf = [0u8; ArrayCommand::MAX_BYTES];
            let n = a.encode(&mut buf).unwrap();
            prop_assert_eq!(n, a.commands.len() * 4);
            prop_assert_eq!(ArrayCommand::decode(&buf[..n]).unwrap(), a);
        }

        #[test]
        fn never_panics(payload in proptest::collection::vec(any::<u8>(), 0..80)) {
            let _ = ArrayCommand::decode(&payload);
        }
    }
}
