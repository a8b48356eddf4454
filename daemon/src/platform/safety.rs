//! The safety core: the front-seat interface state machine of Goby3's
//! `frontseat/interface.cpp` (platforms spec §1c), for every platform, as a pure state
//! machine (time is an input). It decides at every moment whether the back seat may
//! command the vehicle; actuators get anything but a stop only in [`State::Command`].
//!
//! Inputs ([`Inputs`]): the front seat's own state (from the platform's drivers), whether
//! it is providing data (navigation fresher than `nav_stale_after`), whether it has been
//! ignoring our commands, the helm's state (`IVPHELM_STATE`: DRIVE/PARK, `+` for a
//! standby helm, anything else or nothing = not running) and the uptime.
//!
//! | from | to | when |
//! |---|---|---|
//! | STANDBY | LISTEN | the front seat is providing data |
//! | LISTEN | COMMAND | front seat ACCEPTING_COMMANDS and (helm DRIVE or not `require_helm`) |
//! | COMMAND | LISTEN | front seat IN_CONTROL or IDLE |
//! | HELM_ERROR | STANDBY | helm DRIVE |
//! | FS_ERROR | STANDBY | the cause cleared: link back (NOT_CONNECTED), data flowing (NOT_PROVIDING_DATA), or no longer ignoring commands and connected (IGNORING_COMMANDS) |
//! | STANDBY, LISTEN, COMMAND | HELM_ERROR | helm PARK; or `require_helm` and helm not running and (in COMMAND or uptime > `helm_running_timeout`) |
//! | STANDBY, LISTEN, COMMAND | FS_ERROR | NOT_CONNECTED and (not in STANDBY or uptime > `frontseat_connected_timeout`); no data and not in STANDBY; the front seat ignores commands |
//!
//! Deliberate difference from Goby: Goby's FS_ERROR has no way back from
//! IGNORING_COMMANDS (a vehicle whose front seat once stopped acknowledging stays in error
//! until the interface restarts). Here it clears when the front seat is connected and no
//! longer reported as ignoring commands (a reconnection resets the driver's count).
//!
//! [`SafetyCore::update`] applies the table until nothing changes, so one event can go
//! from HELM_ERROR through STANDBY and LISTEN to COMMAND at once (Goby moves one step per
//! tick); every step is returned, so each is posted.

use std::fmt;
use std::time::Duration;

use backseat_protocols::msg::FrontSeatState;

/// The helm's state, from `IVPHELM_STATE`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum HelmState {
    /// No helm has posted a state (or it posted something else).
    #[default]
    NotRunning,
    /// DRIVE (or DRIVE+ from a standby helm).
    Drive,
    /// PARK (or PARK+).
    Park,
}

impl HelmState {
    /// From an `IVPHELM_STATE` value.
    pub fn from_post(s: &str) -> HelmState {
        match s.trim().trim_end_matches('+') {
            "DRIVE" => HelmState::Drive,
            "PARK" => HelmState::Park,
            _ => HelmState::NotRunning,
        }
    }

    /// The name used in status posts.
    pub fn as_str(self) -> &'static str {
        match self {
            HelmState::NotRunning => "NOT_RUNNING",
            HelmState::Drive => "DRIVE",
            HelmState::Park => "PARK",
        }
    }
}

/// Why the interface is in HELM_ERROR.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum HelmError {
    /// The helm parked.
    Park,
    /// No helm is running.
    NotRunning,
}

/// Why the interface is in FS_ERROR.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FsError {
    /// No link to the front seat.
    NotConnected,
    /// No navigation for `nav_stale_after`.
    NotProvidingData,
    /// The front seat ignores our commands.
    IgnoringCommands,
}

/// The interface state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum State {
    /// Waiting for the front seat's data.
    #[default]
    Standby,
    /// Data flows; the back seat may not command.
    Listen,
    /// The back seat commands the vehicle.
    Command,
    /// The helm is parked or not running.
    HelmError(HelmError),
    /// The front seat is unreachable, silent or ignoring us.
    FsError(FsError),
}

impl State {
    /// The state's name (`STANDBY`, ..., `FS_ERROR`).
    pub fn name(self) -> &'static str {
        match self {
            State::Standby => "STANDBY",
            State::Listen => "LISTEN",
            State::Command => "COMMAND",
            State::HelmError(_) => "HELM_ERROR",
            State::FsError(_) => "FS_ERROR",
        }
    }

    /// The reason of an error state, in the form posted (`HELM_PARK`, `FS_NOT_CONNECTED`...).
    pub fn reason(self) -> Option<&'static str> {
        Some(match self {
            State::HelmError(HelmError::Park) => "HELM_PARK",
            State::HelmError(HelmError::NotRunning) => "HELM_NOT_RUNNING",
            State::FsError(FsError::NotConnected) => "FS_NOT_CONNECTED",
            State::FsError(FsError::NotProvidingData) => "FS_NOT_PROVIDING_DATA",
            State::FsError(FsError::IgnoringCommands) => "FS_IGNORING_COMMANDS",
            _ => return None,
        })
    }

    /// Whether actuators may be commanded.
    pub fn may_command(self) -> bool {
        self == State::Command
    }
}

impl fmt::Display for State {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())?;
        if let Some(r) = self.reason() {
            write!(f, ":{r}")?;
        }
        Ok(())
    }
}

/// Settings (the `[platform]` keys of the vehicle config).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyConfig {
    /// Command only while a helm drives (Goby's `require_helm`, default true).
    pub require_helm: bool,
    /// How long after start a missing helm is an error (10 s).
    pub helm_running_timeout: Duration,
    /// How long after start a missing front seat is an error (10 s).
    pub frontseat_connected_timeout: Duration,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        SafetyConfig {
            require_helm: true,
            helm_running_timeout: Duration::from_secs(10),
            frontseat_connected_timeout: Duration::from_secs(10),
        }
    }
}

/// What the core looks at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inputs {
    /// The front seat's state.
    pub frontseat: FrontSeatState,
    /// Navigation is fresher than `nav_stale_after`.
    pub providing_data: bool,
    /// The front seat has been ignoring our commands.
    pub ignoring_commands: bool,
    /// The helm's state.
    pub helm: HelmState,
    /// Time since the daemon started.
    pub uptime: Duration,
}

/// One change of state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Transition {
    /// Before.
    pub from: State,
    /// After.
    pub to: State,
}

/// The state machine.
#[derive(Debug, Clone)]
pub struct SafetyCore {
    cfg: SafetyConfig,
    state: State,
}

impl SafetyCore {
    /// A core in STANDBY.
    pub fn new(cfg: SafetyConfig) -> SafetyCore {
        SafetyCore {
            cfg,
            state: State::Standby,
        }
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.state
    }

    /// Apply the table to `inp` until nothing changes; the steps taken, in order.
    pub fn update(&mut self, inp: &Inputs) -> Vec<Transition> {
        let mut steps = Vec::new();
        // The table cannot cycle within one set of inputs; the bound is a guard.
        for _ in 0..8 {
            let next = self.next(inp);
            if next == self.state {
                break;
            }
            steps.push(Transition {
                from: self.state,
                to: next,
            });
            self.state = next;
        }
        steps
    }

    fn next(&self, inp: &Inputs) -> State {
        let s = self.state;
        let cfg = &self.cfg;
        if matches!(s, State::Standby | State::Listen | State::Command) {
            if inp.helm == HelmState::Park {
                return State::HelmError(HelmError::Park);
            }
            if cfg.require_helm
                && inp.helm == HelmState::NotRunning
                && (s == State::Command || inp.uptime > cfg.helm_running_timeout)
            {
                return State::HelmError(HelmError::NotRunning);
            }
            if inp.frontseat == FrontSeatState::NotConnected
                && (s != State::Standby || inp.uptime > cfg.frontseat_connected_timeout)
            {
                return State::FsError(FsError::NotConnected);
            }
            if !inp.providing_data && s != State::Standby {
                return State::FsError(FsError::NotProvidingData);
            }
            if inp.ignoring_commands {
                return State::FsError(FsError::IgnoringCommands);
            }
        }
        match s {
            State::Standby if inp.providing_data => State::Listen,
            State::Listen
                if inp.frontseat == FrontSeatState::AcceptingCommands
                    && (inp.helm == HelmState::Drive || !cfg.require_helm) =>
            {
                State::Command
            }
            State::Command
                if matches!(
                    inp.frontseat,
                    FrontSeatState::InControl | FrontSeatState::Idle
                ) =>
            {
                State::Listen
            }
            State::HelmError(_) if inp.helm == HelmState::Drive => State::Standby,
            State::FsError(FsError::NotConnected)
                if inp.frontseat != FrontSeatState::NotConnected =>
            {
                State::Standby
            }
            State::FsError(FsError::NotProvidingData) if inp.providing_data => State::Standby,
            State::FsError(FsError::IgnoringCommands)
                if !inp.ignoring_commands && inp.frontseat != FrontSeatState::NotConnected =>
            {
                State::Standby
            }
            other => other,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn inputs(fs: FrontSeatState, data: bool, helm: HelmState, up: u64) -> Inputs {
        Inputs {
            frontseat: fs,
            providing_data: data,
            ignoring_commands: false,
            helm,
            uptime: Duration::from_secs(up),
        }
    }

    use FrontSeatState::{AcceptingCommands as Acc, Idle, InControl, NotConnected as Nc};
    use HelmState::{Drive, NotRunning as Nr, Park};

    fn core_in(state: State) -> SafetyCore {
        let mut c = SafetyCore::new(SafetyConfig::default());
        c.state = state;
        c
    }

    #[test]
    fn helm_states_from_posts() {
        assert_eq!(HelmState::from_post("DRIVE"), Drive);
        assert_eq!(HelmState::from_post("DRIVE+"), Drive);
        assert_eq!(HelmState::from_post("PARK+"), Park);
        assert_eq!(HelmState::from_post("STANDBY"), Nr);
        assert_eq!(HelmState::from_post(""), Nr);
    }

    #[test]
    fn normal_start_reaches_command_only_with_data_acceptance_and_drive() {
        let mut c = SafetyCore::new(SafetyConfig::default());
        // Nothing yet: stay in STANDBY during the grace periods.
        assert!(c.update(&inputs(Nc, false, Nr, 1)).is_empty());
        assert_eq!(c.state(), State::Standby);
        // Data flows: LISTEN; the front seat accepts but the helm is parked: HELM_ERROR.
        c.update(&inputs(Idle, true, Nr, 2));
        assert_eq!(c.state(), State::Listen);
        c.update(&inputs(Acc, true, Park, 3));
        assert_eq!(c.state(), State::HelmError(HelmError::Park));
        // Deploy: the helm drives, straight through STANDBY and LISTEN to COMMAND.
        let steps = c.update(&inputs(Acc, true, Drive, 4));
        let names: Vec<&str> = steps.iter().map(|t| t.to.name()).collect();
        assert_eq!(names, ["STANDBY", "LISTEN", "COMMAND"]);
        assert!(c.state().may_command());
    }

    #[test]
    fn every_row_of_the_table() {
        // STANDBY -> LISTEN.
        let mut c = core_in(State::Standby);
        c.update(&inputs(Idle, true, Nr, 1));
        assert_eq!(c.state(), State::Listen);
        // LISTEN -> COMMAND needs acceptance and DRIVE (require_helm).
        let mut c = core_in(State::Listen);
        c.update(&inputs(Idle, true, Drive, 1));
        assert_eq!(c.state(), State::Listen);
        c.update(&inputs(Acc, true, Drive, 1));
        assert_eq!(c.state(), State::Command);
        // COMMAND -> LISTEN when control is revoked (IN_CONTROL or IDLE).
        for fs in [InControl, Idle] {
            let mut c = core_in(State::Command);
            c.update(&inputs(fs, true, Drive, 20));
            assert_eq!(c.state(), State::Listen, "{fs:?}");
        }
        // HELM_ERROR -> STANDBY on DRIVE (and onwards as far as the inputs allow).
        let mut c = core_in(State::HelmError(HelmError::NotRunning));
        c.update(&inputs(Nc, false, Drive, 1));
        assert_eq!(c.state(), State::Standby);
        // FS_ERROR(NOT_CONNECTED) -> STANDBY when the link is back.
        let mut c = core_in(State::FsError(FsError::NotConnected));
        c.update(&inputs(Nc, false, Drive, 30));
        assert_eq!(c.state(), State::FsError(FsError::NotConnected));
        c.update(&inputs(Idle, false, Drive, 31));
        assert_eq!(c.state(), State::Standby);
        // FS_ERROR(NOT_PROVIDING_DATA) -> STANDBY -> ... when data flows again.
        let mut c = core_in(State::FsError(FsError::NotProvidingData));
        c.update(&inputs(Acc, true, Drive, 30));
        assert_eq!(c.state(), State::Command);
        // Helm PARK is always an error.
        for s in [State::Standby, State::Listen, State::Command] {
            let mut c = core_in(s);
            c.update(&inputs(Acc, true, Park, 1));
            assert_eq!(c.state(), State::HelmError(HelmError::Park), "{s:?}");
        }
        // A helm that is not running: at once in COMMAND, after the timeout elsewhere.
        let mut c = core_in(State::Command);
        c.update(&inputs(Acc, true, Nr, 1));
        assert_eq!(c.state(), State::HelmError(HelmError::NotRunning));
        let mut c = core_in(State::Listen);
        c.update(&inputs(Acc, true, Nr, 5));
        assert_eq!(c.state(), State::Listen);
        c.update(&inputs(Acc, true, Nr, 11));
        assert_eq!(c.state(), State::HelmError(HelmError::NotRunning));
        // Not connected: at once outside STANDBY, after the timeout in STANDBY.
        let mut c = core_in(State::Listen);
        c.update(&inputs(Nc, true, Drive, 1));
        assert_eq!(c.state(), State::FsError(FsError::NotConnected));
        let mut c = core_in(State::Standby);
        c.update(&inputs(Nc, false, Drive, 5));
        assert_eq!(c.state(), State::Standby);
        c.update(&inputs(Nc, false, Drive, 11));
        assert_eq!(c.state(), State::FsError(FsError::NotConnected));
        // No data outside STANDBY: stale nav drops COMMAND.
        let mut c = core_in(State::Command);
        c.update(&inputs(Acc, false, Drive, 20));
        assert_eq!(c.state(), State::FsError(FsError::NotProvidingData));
    }

    #[test]
    fn ignoring_commands_recovers_unlike_gobys() {
        let mut c = core_in(State::Command);
        let mut i = inputs(Acc, true, Drive, 20);
        i.ignoring_commands = true;
        c.update(&i);
        assert_eq!(c.state(), State::FsError(FsError::IgnoringCommands));
        // Still ignoring: stays.
        c.update(&i);
        assert_eq!(c.state(), State::FsError(FsError::IgnoringCommands));
        // Disconnected and still flagged: stays (the flag clears on reconnection).
        i.frontseat = Nc;
        c.update(&i);
        assert_eq!(c.state(), State::FsError(FsError::IgnoringCommands));
        // Reconnected, the driver reset its demerits: back to COMMAND without a restart.
        i.frontseat = Acc;
        i.ignoring_commands = false;
        c.update(&i);
        assert_eq!(c.state(), State::Command);
    }

    #[test]
    fn without_require_helm_commands_with_no_helm() {
        let mut c = SafetyCore::new(SafetyConfig {
            require_helm: false,
            ..SafetyConfig::default()
        });
        c.update(&inputs(Acc, true, Nr, 30));
        assert_eq!(c.state(), State::Command);
        // PARK is still an error.
        c.update(&inputs(Acc, true, Park, 31));
        assert_eq!(c.state(), State::HelmError(HelmError::Park));
    }

    #[test]
    fn display_names() {
        assert_eq!(State::Command.to_string(), "COMMAND");
        assert_eq!(
            State::FsError(FsError::NotProvidingData).to_string(),
            "FS_ERROR:FS_NOT_PROVIDING_DATA"
        );
    }

    fn any_inputs() -> impl Strategy<Value = Inputs> {
        (
            prop_oneof![Just(Nc), Just(Idle), Just(Acc), Just(InControl)],
            any::<bool>(),
            any::<bool>(),
            prop_oneof![Just(Nr), Just(Drive), Just(Park)],
            0u64..40,
        )
            .prop_map(|(fs, data, ign, helm, up)| Inputs {
                frontseat: fs,
                providing_data: data,
                ignoring_commands: ign,
                helm,
                uptime: Duration::from_secs(up),
            })
    }

    proptest! {
        /// Whatever happens, COMMAND is only ever reached with every condition for it.
        #[test]
        fn command_only_when_safe(seq in proptest::collection::vec(any_inputs(), 1..60)) {
            let mut c = SafetyCore::new(SafetyConfig::default());
            for i in &seq {
                c.update(i);
                if c.state().may_command() {
                    prop_assert_eq!(i.frontseat, Acc);
                    prop_assert!(i.providing_data);
                    prop_assert!(!i.ignoring_commands);
                    prop_assert_eq!(i.helm, Drive);
                }
            }
        }
    }
}
