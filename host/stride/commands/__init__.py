"""Sub-commands of the `stride` CLI; each module here registers one (see stride.cli)."""
