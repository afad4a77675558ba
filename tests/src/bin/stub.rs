//! `stub`: a participant that stands in for a solver (spring bed, prescribed values, a function
//! of the read values, or a replayed CSV).

fn main() -> std::process::ExitCode {
    protocol::participant_main(|args| {
        system_tests::stub::StubParticipant::from_scene(&args.scene, &args.name, &args.files_dir())
    })
}
