"""Export targets: one module per controller behind one protocol."""
