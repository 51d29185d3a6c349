"""Time units: the loop keeps time in integer nanoseconds; these convert at the edges."""

from typing import Final

NS_PER_S: Final = 1_000_000_000
NS_PER_MS: Final = 1_000_000
NS_PER_US: Final = 1_000
