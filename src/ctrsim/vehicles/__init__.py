"""Vehicle models: how an agent moves given its law's desired velocity (SPEC section 8).

Each model is one module, a slot of ctrsim.registry.VEHICLES (see there what a slot
module defines); the plant stage of the step dispatches to their `move` kernels
(ctrsim.engine.plant). Their scalar kernels live in vehicles.kernels (the reference
engine calls them too).
"""
