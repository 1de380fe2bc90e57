//! The words a run's life is told in: its status, its mode and its
//! world, and an experiment's status. On the wire and in the database
//! they are the snake_case strings they have always been (`"queued"`,
//! `"live"`, `"external"`, ...), so databases written before these types
//! existed read unchanged.

use serde::{Deserialize, Serialize};

/// Where a run is in its life (column `runs.status`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    Queued,
    Running,
    Done,
    Failed,
    Cancelled,
    Interrupted,
}

impl RunStatus {
    pub const ALL: [RunStatus; 6] = [
        RunStatus::Queued,
        RunStatus::Running,
        RunStatus::Done,
        RunStatus::Failed,
        RunStatus::Cancelled,
        RunStatus::Interrupted,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            RunStatus::Queued => "queued",
            RunStatus::Running => "running",
            RunStatus::Done => "done",
            RunStatus::Failed => "failed",
            RunStatus::Cancelled => "cancelled",
            RunStatus::Interrupted => "interrupted",
        }
    }

    /// Queued or running: the run may still change.
    pub fn is_active(self) -> bool {
        matches!(self, RunStatus::Queued | RunStatus::Running)
    }
}

/// How a run is paced (column `runs.mode`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// As fast as it can.
    #[default]
    Batch,
    /// Paced in real time times `speed`, taking commands while it runs.
    Live,
}

impl Mode {
    pub const ALL: [Mode; 2] = [Mode::Batch, Mode::Live];

    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Batch => "batch",
            Mode::Live => "live",
        }
    }
}

/// What a run senses (column `runs.world`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum World {
    /// The simulated truth drawn from the seed.
    #[default]
    Simulated,
    /// Vehicles outside the service that report telemetry.
    External,
}

impl World {
    pub const ALL: [World; 2] = [World::Simulated, World::External];

    pub fn as_str(self) -> &'static str {
        match self {
            World::Simulated => "simulated",
            World::External => "external",
        }
    }
}

/// Where an experiment is in its life (column `experiments.status`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExperimentStatus {
    Queued,
    Running,
    Done,
    Failed,
    Interrupted,
}

impl ExperimentStatus {
    pub const ALL: [ExperimentStatus; 5] = [
        ExperimentStatus::Queued,
        ExperimentStatus::Running,
        ExperimentStatus::Done,
        ExperimentStatus::Failed,
        ExperimentStatus::Interrupted,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            ExperimentStatus::Queued => "queued",
            ExperimentStatus::Running => "running",
            ExperimentStatus::Done => "done",
            ExperimentStatus::Failed => "failed",
            ExperimentStatus::Interrupted => "interrupted",
        }
    }
}

/// Display, parsing and the database column of each word type: its
/// word, as TEXT on every backend (a stored word this version does not
/// know is a decoding error that names it).
macro_rules! words {
    ($($t:ident),*) => {$(
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl std::str::FromStr for $t {
            type Err = ();

            fn from_str(s: &str) -> Result<Self, ()> {
                $t::ALL.into_iter().find(|v| v.as_str() == s).ok_or(())
            }
        }

        impl<DB: sqlx::Database> sqlx::Type<DB> for $t
        where
            str: sqlx::Type<DB>,
        {
            fn type_info() -> DB::TypeInfo {
                <str as sqlx::Type<DB>>::type_info()
            }

            fn compatible(ty: &DB::TypeInfo) -> bool {
                <str as sqlx::Type<DB>>::compatible(ty)
            }
        }

        impl<'q, DB: sqlx::Database> sqlx::Encode<'q, DB> for $t
        where
            String: sqlx::Encode<'q, DB>,
        {
            fn encode_by_ref(
                &self,
                buf: &mut DB::ArgumentBuffer<'q>,
            ) -> Result<sqlx::encode::IsNull, sqlx::error::BoxDynError> {
                self.as_str().to_owned().encode_by_ref(buf)
            }
        }

        impl<'r, DB: sqlx::Database> sqlx::Decode<'r, DB> for $t
        where
            &'r str: sqlx::Decode<'r, DB>,
        {
            fn decode(value: DB::ValueRef<'r>) -> Result<Self, sqlx::error::BoxDynError> {
                let word = <&'r str as sqlx::Decode<'r, DB>>::decode(value)?;
                word.parse()
                    .map_err(|()| format!("unknown {} {word:?}", stringify!($t)).into())
            }
        }
    )*};
}

words!(RunStatus, Mode, World, ExperimentStatus);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statuses_keep_their_words() {
        for s in RunStatus::ALL {
            let text = serde_json::to_string(&s).unwrap();
            assert_eq!(text, format!("\"{s}\""));
            assert_eq!(s.as_str().parse::<RunStatus>(), Ok(s));
        }
        assert_eq!(serde_json::to_string(&Mode::Live).unwrap(), "\"live\"");
        assert_eq!(
            serde_json::to_string(&World::External).unwrap(),
            "\"external\""
        );
        assert_eq!(
            serde_json::to_string(&ExperimentStatus::Interrupted).unwrap(),
            "\"interrupted\""
        );
    }
}
