"""Deployment tooling of wfdmpc (run from the repository root): ``deploy.netns`` builds a
multi-host test network from Linux network namespaces; ``deploy/secure`` holds TLS/ACL config
templates (the code is :mod:`wfdmpc.bus.security`). See ``deploy/README.md``."""
