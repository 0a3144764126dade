//! The watch loop: moves the follower's messages over the driver's link
//! (a child of `driver`: the only code here that knows tokio and the clock).
//! Every wait is bounded; Ctrl-C ends it cleanly.

use super::{Link, LinkError, Wake};
use crate::link::follow::{Event, FollowConfig, FollowMission, Follower, PointState, Status};
use std::time::Duration;

/// How `watch` ended.
#[derive(Clone, Debug, PartialEq)]
pub struct WatchEnd {
    /// The vehicle landed and disarmed after flying, nothing pending.
    pub finished: bool,
    /// Ctrl-C.
    pub interrupted: bool,
    /// The vehicle said nothing for [`WatchOptions::link_dead`].
    pub link_dead: bool,
    /// A pump OFF was sent and never confirmed.
    pub off_unconfirmed: bool,
    pub states: Vec<PointState>,
    pub status: Status,
}

/// Watch timing beyond the follower's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WatchOptions {
    /// Give up when the vehicle sends nothing for this long.
    pub link_dead: Duration,
    /// A progress callback at least this often.
    pub tick: Duration,
}

impl Default for WatchOptions {
    fn default() -> Self {
        WatchOptions {
            link_dead: Duration::from_secs(30),
            tick: Duration::from_millis(500),
        }
    }
}

impl Link {
    /// The follower configuration for this vehicle.
    pub fn follow_config(&self) -> FollowConfig {
        FollowConfig {
            own: self.own,
            target: self.vehicle.peer,
            flavour: self.vehicle.flavour,
            ..FollowConfig::default()
        }
    }

    /// Follows the sortie until the vehicle lands and disarms, the link
    /// dies, or Ctrl-C. `on_update(event, status)` runs for every event, and
    /// with `None` at least every [`WatchOptions::tick`].
    pub async fn watch(
        &mut self,
        mission: FollowMission,
        cfg: FollowConfig,
        opts: WatchOptions,
        on_update: &mut dyn FnMut(Option<&Event>, &Status),
    ) -> Result<WatchEnd, LinkError> {
        let mut now = self.now();
        let mut f = Follower::new(mission, cfg, now);
        let mut last_heard = now;
        let mut last_tick = now;
        let ctrl_c = tokio::signal::ctrl_c();
        tokio::pin!(ctrl_c);
        let end = |f: &Follower, now, finished, interrupted, link_dead| WatchEnd {
            finished,
            interrupted,
            link_dead,
            off_unconfirmed: f.off_pending(),
            states: f.point_states().to_vec(),
            status: f.status(now),
        };
        loop {
            while let Some(m) = f.poll_transmit() {
                self.send(&m, now).await?;
            }
            while let Some(e) = f.poll_event() {
                on_update(Some(&e), &f.status(now));
            }
            if f.is_finished() {
                return Ok(end(&f, now, true, false, false));
            }
            if now.saturating_sub(last_tick) >= opts.tick {
                last_tick = now;
                on_update(None, &f.status(now));
            }
            let dead_at = last_heard + opts.link_dead;
            if now >= dead_at {
                return Ok(end(&f, now, false, false, true));
            }
            let deadline = f
                .poll_timeout()
                .unwrap_or(now + opts.tick)
                .min(last_tick + opts.tick)
                .min(dead_at);
            match self.wake(deadline, &mut ctrl_c).await? {
                Wake::Message { now: t, from, msg } => {
                    now = t;
                    if from == self.vehicle.peer {
                        last_heard = now;
                    }
                    f.handle_message(now, from, &msg);
                    self.feed_terrain(now, from, &msg).await?;
                }
                Wake::Deadline { now: t } => {
                    now = t;
                    f.handle_timeout(now);
                }
                Wake::Interrupted { now: t } => {
                    now = t;
                    while let Some(e) = f.poll_event() {
                        on_update(Some(&e), &f.status(now));
                    }
                    return Ok(end(&f, now, false, true, false));
                }
            }
        }
    }
}
