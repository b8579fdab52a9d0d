"""Controller and plant blocks of cpstep: one block per file, a numpy core plus a LeafSystem."""
