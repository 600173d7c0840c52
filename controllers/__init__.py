"""Control laws for flexible redundant robots: consume a FlexibleRobot, return torques."""

__all__: list[str] = []
