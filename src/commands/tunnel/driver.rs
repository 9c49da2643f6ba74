//! The tunnel's loop: the instance's services held with the node's settings, a link over a
//! Zenoh session restricted to `scraper/<instance>/`, woken by the peers' arrivals and the
//! local `tick`, polling otherwise; discovery at a slower pace than propagation. A session
//! that lost every peer, or that no longer serves descriptor queries, is closed and opened
//! afresh (see [`super::health`]).

use super::health::{Health, Verdict};
use super::version::VersionPin;
use anyhow::{Context, Result, anyhow};
use bus::service_set::ServiceSet;
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use iceoryx2_integrations_zenoh_link_carrier::ZenohCarrier;
use iceoryx2_link::Link;
use iceoryx2_link_tunnel::Tunnel;
use std::time::{Duration, Instant};
use zenoh::Wait;

/// How often the local services are listed again for a discovery cycle (bridges opened and
/// closed), when the peers' offers have not changed meanwhile (a change starts one at once).
/// Listing parses every service's static configuration: at 50 Hz it was most of a tunnel's
/// CPU (45 % of a core, beside a node at 10 %), and the instance's services exist from the
/// tunnel's start anyway (it holds them).
const DISCOVER_EVERY: Duration = Duration::from_millis(200);
/// How often the session's peers and offers are looked at.
const HEALTH_EVERY: Duration = Duration::from_millis(100);

type ZenohLink = Link<ipc::Service, Tunnel<ZenohCarrier>>;

/// How one session ended.
enum Ended {
    /// SIGINT/SIGTERM.
    Stopped,
    /// Given up for a fresh session, for this reason.
    Reopen(String),
}

/// Runs the tunnel until SIGINT/SIGTERM, or until a peer of another wire version shows up.
pub fn run(instance: &str, zenoh_config: zenoh::Config, announced: u32, poll: Duration) -> Result<()> {
    // Install iceoryx2's handlers (they record the signal) now, as the node and the gateways do:
    // the wait set would install them at its first wait only, and a SIGTERM during the start-up
    // (opening the session and the bridges, a second or more) ended the tunnel uncleanly.
    let _ = iceoryx2_bb_posix::signal::SignalHandler::termination_requested();
    let config = bus::services::config()?;
    // The services, created here with the node's settings and wire version unless the node
    // (or an earlier tunnel) made them: what a mirror of them on this host must look like.
    // They outlive the sessions, so a local client never sees them go.
    let keeper = NodeBuilder::new()
        .name(&NodeName::new(&format!("scraper-tunnel-{instance}")).expect("a valid node name"))
        .config(&config)
        .create::<ipc::Service>()
        .map_err(|e| anyhow!("cannot create the tunnel's iceoryx2 node: {e:?}"))?;
    let services = ServiceSet::hold(&keeper, instance)?;
    let ticks = services
        .tick()
        .listener_builder()
        .create()
        .map_err(|e| anyhow!("cannot listen to scraper/{instance}/tick: {e:?}"))?;
    let mut reopening = false;
    loop {
        let session = open_session(&zenoh_config, reopening)?;
        reopening = true;
        match run_session(instance, &config, &session, &ticks, announced, poll)? {
            Ended::Stopped => break,
            Ended::Reopen(why) => say(format_args!("tunnel: {why}; opening a fresh zenoh session")),
        }
    }
    say(format_args!("tunnel: stopped"));
    Ok(())
}

/// A status line on stdout. A stdout that has gone (a closed pipe, a restarted journal) ends
/// the line, not the tunnel: `println!` would panic.
fn say(line: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let _ = writeln!(std::io::stdout(), "{line}");
}

/// How many times a fresh session is tried, a second apart, before the tunnel gives up.
const REOPEN_TRIES: u32 = 30;

/// Opens a session; a fresh one after a lost link is tried again for a while (its listening
/// port may be a moment from free), the first not (a bad endpoint is the user's to fix).
fn open_session(zenoh_config: &zenoh::Config, reopening: bool) -> Result<zenoh::Session> {
    let mut tries = 0;
    loop {
        match zenoh::open(zenoh_config.clone()).wait() {
            Ok(session) => return Ok(session),
            Err(e) if reopening && tries < REOPEN_TRIES => {
                tries += 1;
                tracing::warn!("cannot open a fresh zenoh session yet ({e}); trying again in 1 s");
                std::thread::sleep(Duration::from_secs(1));
            }
            Err(e) => return Err(anyhow!("cannot open the zenoh session: {e}")),
        }
    }
}

/// Carries the services over one session until it is stopped or given up; closes it.
fn run_session(
    instance: &str,
    config: &iceoryx2::config::Config,
    session: &zenoh::Session,
    ticks: &Listener<ipc::Service>,
    announced: u32,
    poll: Duration,
) -> Result<Ended> {
    let pin = VersionPin::announce(session, instance, announced)?;
    let carrier =
        ZenohCarrier::open(session.clone()).map_err(|e| anyhow!("cannot start the zenoh carrier: {e}"))?;
    let offers = carrier.watch();
    let link_node = NodeBuilder::new()
        .config(config)
        .create::<ipc::Service>()
        .map_err(|e| anyhow!("cannot create the link's iceoryx2 node: {e:?}"))?;
    let prefix = format!("scraper/{instance}/");
    let mut link: ZenohLink = Link::new(link_node, Tunnel::new(carrier, config))
        .with_filter(move |name: &ServiceName| name.as_str().starts_with(&prefix));

    let waitset = WaitSetBuilder::new()
        .create::<ipc::Service>()
        .map_err(|e| anyhow!("cannot create the tunnel's wait set: {e:?}"))?;
    let arrivals = link.listener().map_err(|e| anyhow!("cannot listen for the peers' arrivals: {e:?}"))?;
    let _a = waitset.attach_notification(&arrivals).map_err(|e| anyhow!("wait set: {e:?}"))?;
    let _t = waitset.attach_notification(ticks).map_err(|e| anyhow!("wait set: {e:?}"))?;

    say(format_args!(
        "tunnel: scraper/{instance}/ over zenoh as peer {} (wire version {announced})",
        session.zid()
    ));
    let mut health = Health::default();
    let mut last_discovery: Option<(Instant, u64)> = None;
    let mut last_health = Instant::now();
    let mut carry = || -> Result<Ended> {
        loop {
            pin.check()?;
            let generation = offers.generation();
            if last_discovery.is_none_or(|(t, g)| g != generation || t.elapsed() >= DISCOVER_EVERY) {
                // A failed cycle leaves the link usable for the next one (a peer that went away).
                let _ = link.discover();
                last_discovery = Some((Instant::now(), generation));
            }
            if last_health.elapsed() >= HEALTH_EVERY {
                let peers = session.info().peers_zid().wait().count();
                if let Verdict::Reopen(why) = health.look(peers, offers.longest_pending()) {
                    return Ok(Ended::Reopen(why));
                }
                last_health = Instant::now();
            }
            let _ = link.propagate();
            let run = waitset
                .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, poll)
                .context("the tunnel's wait set failed")?;
            if matches!(run, WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) {
                return Ok(Ended::Stopped);
            }
            let _ = arrivals.try_wait(|_| {});
            let _ = ticks.try_wait(|_| {});
        }
    };
    let ended = carry();
    // Closed before the link, the carrier and the pin are dropped (at the end of this
    // function), so that their undeclarations are not pushed to a peer that may not read them.
    if let Err(e) = session.close().wait() {
        tracing::warn!("closing the zenoh session: {e}");
    }
    ended
}
