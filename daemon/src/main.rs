//! The `backseat` binary: a thin wrapper over the `backseat` library.

fn main() -> anyhow::Result<()> {
    anyhow::bail!("backseat: no subcommands are implemented yet")
}
