//! `trifuse`: the command line (`src/cli/`: one file per subcommand).

mod cli;

fn main() {
    cli::main()
}
