//! `groundstation`: the TurtleBot ground station.
fn main() {
    eprintln!(
        "groundstation: the live station is not built yet; run `cargo run -p firmware-shim -- --pty` for the simulated robot"
    );
    std::process::exit(2);
}
