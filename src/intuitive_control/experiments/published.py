"""Published plant models as scenarios."""


def published_cases() -> list[dict]:
    return []
