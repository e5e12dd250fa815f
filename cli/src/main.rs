fn main() {
    bound_cli::main();
}
