fn main() {
    std::process::exit(gridmap::app::main());
}
