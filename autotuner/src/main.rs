//! `autotuner`: see `autotuner --help`. Exit codes: 0 success, 1 failure, 2 bad usage.

mod cli;

use autotuner::{beta_table, bundle, energy, table1, traces};
use clap::Parser;
use cli::commands;
use cli::{Cli, Command, EnergyFormat, FamilyArg, TableFormat};
use landing::beta::Family;
use landing::{Descent, ProfileOptions, Vehicle};
use std::process::ExitCode;

/// A failure and the exit code it maps to.
pub(crate) enum Failure {
    /// The arguments were wrong (exit 2).
    Usage(String),
    /// The work failed (exit 1).
    Run(String),
    /// The user stopped the work (Ctrl-C) and what was done is kept (exit 130, as for SIGINT).
    Stopped(String),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Usage(m)) => {
            eprintln!("error: {m}");
            ExitCode::from(2)
        }
        Err(Failure::Run(m)) => {
            eprintln!("error: {m}");
            ExitCode::from(1)
        }
        Err(Failure::Stopped(m)) => {
            eprintln!("stopped: {m}");
            ExitCode::from(130)
        }
    }
}

/// Bad values of the user's arguments are usage errors.
fn usage(e: landing::Error) -> Failure {
    Failure::Usage(e.to_string())
}

fn run(cli: Cli) -> Result<(), Failure> {
    let vehicle = Vehicle::rolling_spider();
    match cli.command {
        Command::Profiles(a) => {
            let descent = Descent::new(a.h_start, a.h_end, 0.0).map_err(usage)?;
            let settings = table1::Settings {
                ts: a.ts,
                window: a.window,
                ..Default::default()
            };
            let rows = table1::rows(&vehicle, descent, settings).map_err(usage)?;
            if a.json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&rows).map_err(|e| Failure::Run(e.to_string()))?
                );
            } else {
                print!("{}", table1::format_text(&rows, &descent));
            }
        }
        Command::BetaTable(a) => {
            let family = match a.family {
                FamilyArg::FalseZero => Family::FalseZero,
                FamilyArg::SpeedPenalty => Family::SpeedPenalty,
            };
            let rows = beta_table::rows(&vehicle, family, a.ts).map_err(usage)?;
            match a.format {
                TableFormat::Text => print!("{}", beta_table::format_text(&rows, family)),
                TableFormat::Csv => print!("{}", beta_table::format_csv(&rows)),
            }
        }
        Command::ReferenceTrace(a) => {
            let descent = Descent::new(a.h_start, a.h_end, a.t_start).map_err(usage)?;
            let options = ProfileOptions {
                beta: a.beta,
                t_land: a.t_land,
                v_touchdown: a.v_touchdown,
            };
            print!(
                "{}",
                traces::reference_csv(&vehicle, a.profile, descent, options, a.dt, a.stop).map_err(usage)?
            );
        }
        Command::PlantTrace(a) => {
            let text = std::fs::read_to_string(&a.thrust_table)
                .map_err(|e| Failure::Usage(format!("--thrust-table {}: {e}", a.thrust_table.display())))?;
            let thrust = traces::parse_thrust_table(&text)
                .map_err(|e| Failure::Usage(format!("--thrust-table {}: {e}", a.thrust_table.display())))?;
            let vehicle = Vehicle {
                tau_motor: a.tau_motor,
                ..vehicle
            };
            print!(
                "{}",
                traces::plant_csv(&vehicle, a.z0, a.vz0, &thrust, a.dt).map_err(usage)?
            );
        }
        Command::SensingTrace(a) => {
            let text = std::fs::read_to_string(&a.states)
                .map_err(|e| Failure::Usage(format!("--states {}: {e}", a.states.display())))?;
            let states = traces::parse_state_table(&text)
                .map_err(|e| Failure::Usage(format!("--states {}: {e}", a.states.display())))?;
            let config = a.sensor.apply(landing::SensorConfig {
                sample_time: a.dt,
                seed: a.seed,
                ..landing::SensorConfig::rolling_spider()
            });
            print!("{}", traces::sensing_csv(config, &states).map_err(usage)?);
        }
        Command::Pareto(a) => commands::pareto(a)?,
        Command::EnergyTable(a) => {
            let rows = energy::altitude_table(&vehicle).map_err(|e| Failure::Run(e.to_string()))?;
            match a.format {
                EnergyFormat::Csv => print!("{}", energy::altitude_csv(&rows)),
                EnergyFormat::C => print!("{}", energy::altitude_c_header(&rows)),
            }
        }
        Command::Tune(a) => commands::tune(a)?,
        Command::Schedule(a) => commands::schedule(a)?,
        Command::Simulate(a) => commands::simulate(a)?,
        Command::Ssp(a) => commands::ssp(a)?,
        Command::Evaluate(a) => commands::evaluate(a)?,
        Command::Bench(a) => commands::bench(a)?,
        Command::Methods(a) => commands::methods(a)?,
        Command::PlantWorker(a) => autotuner::fmu::isolated::serve(&a.fmu, &a.socket)
            .map_err(|m| Failure::Run(format!("plant worker: {m}")))?,
        Command::Bundle(a) => {
            let workspace = a.workspace.unwrap_or_else(bundle::default_workspace);
            for path in bundle::bundle(&workspace).map_err(Failure::Run)? {
                println!("{}", path.display());
            }
        }
    }
    Ok(())
}
