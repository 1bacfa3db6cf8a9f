//! The three attitude channels and a value per channel: the ground floor the controllers, the
//! gain sets, the scenarios and the envs all stand on, so that none of them imports another for
//! its channel names.
//!
//! Order: body-axis order x, y, z = roll, yaw, pitch, everywhere ([`Channel::ALL`],
//! [`PerChannel::to_array`]).

use std::ops::{Index, IndexMut};

use crate::error::{Error, Result};

/// An attitude channel. The discriminant is the body axis: roll about x1, yaw about y1, pitch about z1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    /// About the body axis x1 (angle `gamma`).
    Roll = 0,
    /// About the body axis y1 (angle `psi`).
    Yaw = 1,
    /// About the body axis z1 (angle `phi`).
    Pitch = 2,
}

impl Channel {
    /// In body-axis order x, y, z.
    pub const ALL: [Channel; 3] = [Channel::Roll, Channel::Yaw, Channel::Pitch];
    /// The names [`Channel::by_name`] accepts, in body-axis order like [`Channel::ALL`].
    pub const NAMES: [&'static str; 3] = ["roll", "yaw", "pitch"];

    /// The channel named `roll`, `yaw` or `pitch`; any other name is refused, listing those.
    pub fn by_name(name: &str) -> Result<Self> {
        match name {
            "pitch" => Ok(Channel::Pitch),
            "yaw" => Ok(Channel::Yaw),
            "roll" => Ok(Channel::Roll),
            other => Err(Error::unknown("channel", other, &Self::NAMES)),
        }
    }

    /// The channel's name, as gains files and [`Channel::by_name`] spell it.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Pitch => "pitch",
            Channel::Yaw => "yaw",
            Channel::Roll => "roll",
        }
    }
}

/// One value per attitude channel, by name: the typed triple of every per-channel quantity.
/// Arrays of it are in body-axis order x, y, z = roll, yaw, pitch ([`PerChannel::to_array`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PerChannel<T> {
    /// About the body x axis (`gamma`).
    pub roll: T,
    /// About the body y axis (`psi`).
    pub yaw: T,
    /// About the body z axis (`phi`).
    pub pitch: T,
}

impl<T> PerChannel<T> {
    /// `f(channel)` for each channel.
    pub fn from_fn(mut f: impl FnMut(Channel) -> T) -> Self {
        PerChannel {
            roll: f(Channel::Roll),
            yaw: f(Channel::Yaw),
            pitch: f(Channel::Pitch),
        }
    }

    /// As an array in body-axis order `[roll, yaw, pitch]`.
    pub fn to_array(self) -> [T; 3] {
        [self.roll, self.yaw, self.pitch]
    }
}

impl<T> Index<Channel> for PerChannel<T> {
    type Output = T;
    fn index(&self, c: Channel) -> &T {
        match c {
            Channel::Roll => &self.roll,
            Channel::Yaw => &self.yaw,
            Channel::Pitch => &self.pitch,
        }
    }
}

impl<T> IndexMut<Channel> for PerChannel<T> {
    fn index_mut(&mut self, c: Channel) -> &mut T {
        match c {
            Channel::Roll => &mut self.roll,
            Channel::Yaw => &mut self.yaw,
            Channel::Pitch => &mut self.pitch,
        }
    }
}
