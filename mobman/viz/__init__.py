"""What a person looks at: matplotlib figures and MeshCat HTML animations."""
