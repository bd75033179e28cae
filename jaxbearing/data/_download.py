"""Fetch CWRU records from the CWRU Bearing Data Center, checked by sha256 (pooch).

The hashes are those of the copies in `shared/data` (MANIFEST.md), byte-identical to
the mirrored originals; pooch refuses a download whose hash differs. Not run by the tests
(no network there).
"""

import pathlib


BASE_URL = "https://engineering.case.edu/sites/default/files/{number}.mat"

# CWRU number -> (file name used in this project, sha256)
CWRU_REGISTRY = {
    97: ("normal_0_97.mat", "16bf48babcf1c7ac224bc1a81cd9eafdb27e42d5cf559761907e067e8eeadf3c"),
    105: ("12k_Drive_End_IR007_0_105.mat",
          "f80b0ea04fd06b372a0eaec7c056543ea37e4bb4727a5b173d2a5bacd2aa9cab"),
    118: ("12k_Drive_End_B007_0_118.mat",
          "b00628f8dd8d1d930af77fa465d1e5cdb385fe259489053f91f3680bda7f640e"),
    130: ("12k_Drive_End_OR007@6_0_130.mat",
          "35a095307d0971477049b343a1b5981dde465a58fb7f233ad89b035068c1717d"),
    209: ("12k_Drive_End_IR021_0_209.mat",
          "9f723d6d9d2eba714c6dc50f99321dffa73d8b1e4d3605675b2c2251511eff80"),
    222: ("12k_Drive_End_B021_0_222.mat",
          "fcc0ee740fa123b1f4683f555458891719efb2857afd9fdee63e8fde0ed14469"),
    234: ("12k_Drive_End_OR021@6_0_234.mat",
          "ebcbdb96612e8085bbdbf81f0e5e8e8a8d1a693d1ec559c4894f7792771aa9b2"),
}


def fetch_cwru(number: int, folder="~/.cache/jaxbearing/cwru") -> pathlib.Path:
    """Download CWRU record `number` (one of `CWRU_REGISTRY`) into `folder`, verify its
    sha256, and return the local path (named so that `load_cwru` knows its rate)."""
    import pooch

    if number not in CWRU_REGISTRY:
        raise ValueError(f"no checksum known for CWRU record {number}; known: "
                         f"{sorted(CWRU_REGISTRY)}")
    name, sha = CWRU_REGISTRY[number]
    path = pooch.retrieve(BASE_URL.format(number=number), known_hash=f"sha256:{sha}",
                          fname=name, path=pathlib.Path(folder).expanduser(),
                          progressbar=False)
    return pathlib.Path(path)
