"""Model reduction, weights, Youla parameterization, structured singular value, D-K iteration."""

__all__: list[str] = []
