"""Recording subcommands (replay, demo data): registered here once the recordings package lands."""


def register(sub) -> None:
    return None
