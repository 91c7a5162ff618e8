"""Multi-host deployments on one machine: network namespaces, a hosts-file runner, probes.

``python -m deploy.netns --help`` (from the repository root, as root); see
``deploy/README.md``.
"""
