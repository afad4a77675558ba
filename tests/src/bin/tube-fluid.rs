//! `tube-fluid`: the elastic tube's fluid as a coupling participant.

fn main() -> std::process::ExitCode {
    protocol::participant_main(|args| system_tests::tube::TubeFluid::from_scene(&args.scene, &args.name))
}
