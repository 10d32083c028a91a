"""Native (C) builds of pupu3's FMUs: the physics traced from pupu3's own Python with CasADi's
symbolic scalars and generated as C at build time, behind a small hand-written FMI glue
(docs/fmus.md, "Native FMUs")."""
