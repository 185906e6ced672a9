"""The base-parameter split in a model file: written, read back, and every malformed key refused."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from carote.identification import BaseParameters, ModelFileError
from carote.identification.model_document import (
    DocumentReader,
    base_parameters_document,
    read_base_parameters,
)

NAMES = ("m", "mx", "my", "Izz", "fv")


def _split(margin: float = 12.5) -> BaseParameters:
    return BaseParameters(
        NAMES,
        np.array([3, 0, 4]),
        np.array([1, 2]),
        np.array([[0.5, -1.0], [0.0, 2.0], [1.5, 0.25]]),
        ("Izz+", "m+", "fv"),
        1e-8,
        margin,
    )


def _document(**changes: object) -> dict[str, object]:
    document = json.loads(json.dumps(base_parameters_document(_split())))
    document.update(changes)
    return document


@pytest.mark.parametrize("margin", [12.5, math.inf])
def test_the_split_reads_back_as_written(margin: float) -> None:
    split = _split(margin)
    text = json.dumps(base_parameters_document(split))
    back = read_base_parameters(DocumentReader(json.loads(text), "f.json"), NAMES)
    assert back.standard_names == split.standard_names
    assert back.names == split.names
    assert np.array_equal(back.independent, split.independent)
    assert np.array_equal(back.dependent, split.dependent)
    assert np.array_equal(back.dependency, split.dependency)
    assert back.tolerance == split.tolerance
    assert back.rank_margin == margin
    assert np.array_equal(back.matrix(), split.matrix())


@pytest.mark.parametrize(
    ("changes", "key", "words"),
    [
        ({"independent": [3, 0.0, 4.7]}, "independent", "whole numbers"),  # not truncated to 4
        ({"independent": [3, True, 4]}, "independent", "whole numbers"),
        ({"independent": [3, 0, 9]}, "independent", "0..4"),
        ({"dependent": [1, 3]}, "independent", "exactly once"),
        ({"dependency": [[0.5, -1.0], [0.0, 2.0]]}, "dependency", "shape (3, 2)"),
        ({"tolerance": 1.5}, "tolerance", "(0, 1)"),
        ({"rank_margin": "big"}, "rank_margin", "number or null"),
        ({"standard_names": ["m"]}, "standard_names", "do not match"),
    ],
)
def test_a_malformed_split_is_refused_naming_the_file_and_key(
    changes: dict[str, object], key: str, words: str
) -> None:
    with pytest.raises(ModelFileError) as caught:
        read_base_parameters(DocumentReader(_document(**changes), "model.json"), NAMES)
    message = str(caught.value)
    assert "model.json" in message
    assert key in message
    assert words in message


def test_a_missing_rank_margin_reads_as_infinite_and_a_missing_key_is_named() -> None:
    document = _document()
    del document["rank_margin"]
    assert math.isinf(read_base_parameters(DocumentReader(document, "f"), NAMES).rank_margin)
    del document["dependency"]
    with pytest.raises(ModelFileError, match="dependency"):
        read_base_parameters(DocumentReader(document, "f"), NAMES)
    with pytest.raises(ModelFileError, match="JSON object"):
        DocumentReader([1, 2], "f")
