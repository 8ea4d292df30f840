"""The ILC simulator: robust ILC trials, classical ILC laws, the 2-DOF manipulator, adaptive ILC."""

__all__: list[str] = []
