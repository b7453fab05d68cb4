"""What a person looks at: plots and the 3-D viewer's page, off the planning path."""
