"""The project's FMUs: pythonfmu slave classes (thin adapters) and the builder that packs them.

Each slave lives in a module of its own with a name unique across the project's FMUs, since
pythonfmu imports a slave by its module name and two FMUs with one module name would collide
in one process.
"""
