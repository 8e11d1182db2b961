"""The 30 PartNet-Mobility categories of the paper's benchmark (Appendix B), in PartNet's CamelCase names.

20 seen categories make the training data; 10 unseen ones appear only at test time. The abbreviation is the
paper's icon code (Table of icons), used in compact tables.
"""

from __future__ import annotations

SEEN_CATEGORIES: dict[str, str] = {
    "Safe": "S",
    "Door": "D",
    "Display": "DS",
    "Refrigerator": "RF",
    "Laptop": "LT",
    "Lighter": "LI",
    "Microwave": "MW",
    "Mouse": "MO",
    "Box": "BX",
    "TrashCan": "TC",
    "KitchenPot": "KP",
    "Suitcase": "SU",
    "Pliers": "PL",
    "StorageFurniture": "SF",
    "Remote": "RM",
    "Bottle": "B",
    "FoldingChair": "FD",
    "Toaster": "TS",
    "Lamp": "L",
    "Dispenser": "DP",
}
UNSEEN_CATEGORIES: dict[str, str] = {
    "Toilet": "TL",
    "Scissors": "SC",
    "Table": "T",
    "Stapler": "ST",
    "Kettle": "K",
    "USB": "U",
    "Switch": "SW",
    "WashingMachine": "WM",
    "Faucet": "FC",
    "Phone": "PH",
}
ALL_CATEGORIES: dict[str, str] = {**SEEN_CATEGORIES, **UNSEEN_CATEGORIES}

CATEGORY_GROUPS = ("seen", "unseen", "all")


def is_seen(category: str) -> bool:
    """Whether ``category`` is one of the 20 training (seen) categories."""
    check_category(category)
    return category in SEEN_CATEGORIES


def check_category(category: str) -> str:
    """Returns ``category`` if it is a known category name.

    Raises:
        ValueError: naming the closest spelling, e.g. ``storage_furniture`` -> ``StorageFurniture``.
    """
    if category in ALL_CATEGORIES:
        return category
    squashed = category.replace("_", "").replace("-", "").replace(" ", "").lower()
    for name in ALL_CATEGORIES:
        if name.lower() == squashed:
            raise ValueError(f"Unknown category {category!r}: did you mean {name!r}? (PartNet's CamelCase)")
    raise ValueError(
        f"Unknown category {category!r}. Use one of {', '.join(CATEGORY_GROUPS)} or a PartNet category: "
        f"{', '.join(ALL_CATEGORIES)}."
    )


def resolve_task(task: str) -> list[str]:
    """Expands a task flag (``seen`` | ``unseen`` | ``all`` | a category | comma-separated categories)."""
    if task == "seen":
        return list(SEEN_CATEGORIES)
    if task == "unseen":
        return list(UNSEEN_CATEGORIES)
    if task == "all":
        return list(ALL_CATEGORIES)
    names = [t.strip() for t in task.split(",") if t.strip()]
    if not names:
        raise ValueError(
            "The task flag is empty: use seen, unseen, all or a category such as StorageFurniture."
        )
    return [check_category(n) for n in names]
