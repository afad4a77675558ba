//! `tube-solid`: the elastic tube's wall as a coupling participant.

fn main() -> std::process::ExitCode {
    protocol::participant_main(|args| system_tests::tube::TubeSolid::from_scene(&args.scene, &args.name))
}
