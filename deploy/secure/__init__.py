"""Secure (mutual TLS + ACL) deployment templates; the code is :mod:`wfdmpc.bus.security`."""
