//! The terrain loop: moves a terrain [`Load`]'s messages over the driver's
//! link (a child of `driver`), and answers `TERRAIN_REQUEST`s while other
//! loops run (`watch --dem`). Every wait is bounded; Ctrl-C ends it cleanly.

use super::{Link, LinkError, Wake};
use crate::link::engine::Peer;
use crate::link::terrain::{
    Check, Load, LoadSummary, LoadTiming, ServeStats, Server, TerrainSource,
};
use mavlink::dialects::ardupilotmega::MavMessage;
use std::collections::VecDeque;
use std::time::Duration;

/// A DEM answering the vehicle's terrain requests beside another loop.
pub struct TerrainFeed {
    server: Server,
    src: Box<dyn TerrainSource>,
}

impl Link {
    /// Loads the ground of `checks` into the vehicle's terrain database
    /// from `src`; `progress(places loaded, places)` after each event.
    pub async fn load_terrain(
        &mut self,
        src: &dyn TerrainSource,
        checks: Vec<Check>,
        timing: LoadTiming,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<LoadSummary, LinkError> {
        let mut now = self.now();
        let mut load = Load::new(src, self.vehicle.peer, checks, timing, now);
        let ctrl_c = tokio::signal::ctrl_c();
        tokio::pin!(ctrl_c);
        loop {
            while let Some(m) = load.poll_transmit() {
                self.send(&m, now).await?;
            }
            if let Some(outcome) = load.take_outcome() {
                return outcome.map_err(LinkError::from);
            }
            let (done, total) = load.progress();
            progress(done, total);
            let deadline = load
                .poll_timeout()
                .unwrap_or_else(|| self.now() + Duration::from_secs(1));
            match self.wake(deadline, &mut ctrl_c).await? {
                Wake::Message { now: t, from, msg } => {
                    now = t;
                    load.handle_message(now, from, &msg);
                }
                Wake::Deadline { now: t } => {
                    now = t;
                    load.handle_timeout(now);
                }
                Wake::Interrupted { .. } => {
                    load.cancel();
                    return Err(LinkError::Interrupted("terrain load"));
                }
            }
        }
    }

    /// From now on, the vehicle's `TERRAIN_REQUEST`s are answered from
    /// `src` by the loops that support it (`watch`).
    pub fn serve_terrain(&mut self, src: Box<dyn TerrainSource>) {
        self.terrain = Some(TerrainFeed {
            server: Server::new(self.vehicle.peer),
            src,
        });
    }

    /// What the terrain feed served so far.
    pub fn terrain_stats(&self) -> Option<&ServeStats> {
        self.terrain.as_ref().map(|t| &t.server.stats)
    }

    /// Answers `msg` when it is a terrain request and a feed is on.
    pub(crate) async fn feed_terrain(
        &mut self,
        now: Duration,
        from: Peer,
        msg: &MavMessage,
    ) -> Result<(), LinkError> {
        let Some(feed) = self.terrain.as_mut() else {
            return Ok(());
        };
        let mut out = VecDeque::new();
        feed.server
            .handle(now, from, msg, feed.src.as_ref(), &mut out);
        for m in out {
            self.send(&m, now).await?;
        }
        Ok(())
    }
}
