"""The simulation: scenes (basket, table), towel kinds and their cited physics, the
seeded pre-deformation, layouts, divergence checks, the physics presets, known test cases
and simulated fabric tests. Modules are imported one by one (``towelsim.sim.scene``); this
package imports nothing itself."""
