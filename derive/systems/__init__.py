"""The (2, 3, 5) machines of Fig. 1, each derived from its own constraints, and the user's own systems.

One module per machine (snake, trailer, body, monge; the sphere in derive/sphere.py) builds a
:class:`~derive.systems.model.Model`; ``emit`` writes a Model into a folder that
crosschain.systems loads; ``check`` compares every derived model with the published one
(generated/systems/SYSTEMS.md, generated/systems/check.json); ``user`` reads a user's file of two fields.
"""

BUILTIN = ("snake", "trailer", "body", "monge")  # generated/systems/<name>/, in this order


def builtin_models():
    """The Models of the built-in machines, by name."""
    from derive.systems import body, monge, snake, trailer

    return {"snake": snake.model(), "trailer": trailer.model(), "body": body.model(), "monge": monge.model()}
