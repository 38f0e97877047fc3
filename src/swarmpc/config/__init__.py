"""Scenario configuration: the frozen, validated schema, loading/dumping/overrides, and the shipped
scenario files.
"""
