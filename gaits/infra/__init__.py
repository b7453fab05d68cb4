"""Shared infrastructure of every stage.

The root error, YAML with source positions, validated field types, lazy exports and
imports, the output folder writer and the parallel map. It imports nothing of hexaplan's
stages, so every stage may import it.
"""
