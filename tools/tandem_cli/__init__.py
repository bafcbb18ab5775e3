"""The `tandem` command: runs Tandem's services as local processes from deploy/compose.yaml."""
