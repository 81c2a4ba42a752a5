//! The small subcommands: `frequencies` (E1–E5), `resonance` (the linearised estimates
//! E17–E20 beside a sweep's peaks), `completions` and `health`.

use crate::api::ops::*;
use crate::api::FrequenciesJson;
use crate::cli::args::{Cli, CompletionsArgs, FrequenciesArgs, HealthArgs, ResonanceArgs};
use crate::cli::table::{print_frequencies, print_summary};
use crate::cli::target::{grpc_health, Target};
use crate::server::convert::FrequenciesRequest;
use crate::service;
use crate::service::ops;
use anyhow::{bail, Context};
use std::sync::atomic::AtomicBool;

pub(crate) fn frequencies(args: FrequenciesArgs) -> anyhow::Result<()> {
    let FrequenciesArgs {
        target,
        rpm,
        model,
        json,
    } = args;
    // A closed-form result: without a server it runs in-process, as it always has.
    let target = match (&target.server, target.local) {
        (Some(_), false) => target.resolve()?,
        _ => Target::Local,
    };
    let req = FrequenciesRequest {
        model: Some(model.load()?),
        speed_rpm: Some(rpm),
    };
    let f: FrequenciesJson = target.call("/v1/frequencies", &req, |q| {
        service::frequencies(q.model.as_ref(), q.speed_rpm)
    })?;
    if json {
        println!("{}", serde_json::to_string_pretty(&f)?);
    } else {
        print_frequencies(&f);
    }
    Ok(())
}

pub(crate) fn resonance(args: ResonanceArgs) -> anyhow::Result<()> {
    let ResonanceArgs {
        target,
        model,
        from,
        to,
        step,
        json,
    } = args;
    let target = target.resolve()?;
    let req = ResonanceRequest {
        model: Some(model.load()?),
        from_rpm: Some(from),
        to_rpm: Some(to),
        step_rpm: Some(step),
        ..Default::default()
    };
    let r: ResonanceResponse = target.call("/v1/resonance", &req, |q| {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        ops::resonance(q, &AtomicBool::new(false), cores)
    })?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        print_summary(&SweepSummaryJson {
            resonances: r.resonances,
            jumps: r.jumps,
            linear_estimates: r.linear_estimates,
            ..Default::default()
        });
    }
    Ok(())
}

pub(crate) fn completions(args: CompletionsArgs) -> anyhow::Result<()> {
    let CompletionsArgs { shell } = args;
    use clap::CommandFactory;
    clap_complete::generate(
        shell,
        &mut Cli::command(),
        "bearing",
        &mut std::io::stdout(),
    );
    Ok(())
}

pub(crate) fn health(args: HealthArgs) -> anyhow::Result<()> {
    let HealthArgs { server, timeout_ms } = args;
    let timeout = std::time::Duration::from_millis(timeout_ms);
    match server.split_once("://").map(|(scheme, _)| scheme) {
        Some("grpc") => {
            grpc_health(&server, timeout)?;
            println!("{server}: serving (grpc.health.v1)");
            return Ok(());
        }
        Some("http" | "https") => {}
        _ => bail!("--server: unsupported URL {server:?}: use http://HOST:PORT or https://HOST:PORT (REST) or grpc://HOST:PORT (gRPC)"),
    }
    let base = server.trim_end_matches('/');
    let http = reqwest::blocking::Client::builder()
        .timeout(timeout)
        .build()?;
    for path in ["/healthz", "/readyz"] {
        let url = format!("{base}{path}");
        let r = http
            .get(&url)
            .send()
            .with_context(|| format!("GET {url}"))?;
        if !r.status().is_success() {
            bail!("{url}: HTTP {}", r.status().as_u16());
        }
    }
    println!("{base}: healthy and ready");
    Ok(())
}
