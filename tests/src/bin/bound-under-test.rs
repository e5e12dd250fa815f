//! The `bound` command, built here so the cross-process tests always run
//! the current code (`bound-under-test`, so it does not collide with the real `bound`).
fn main() {
    bound_cli::main();
}
