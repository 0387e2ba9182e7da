"""The simulator's pool renderer: scene, objects, textures, water, camera."""
