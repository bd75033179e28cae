"""Fetch CWRU records from the CWRU Bearing Data Center, checked by sha256 (pooch).

The hashes are those of the copies in `shared/data` (MANIFEST.md), byte-identical to
the mirrored originals; pooch refuses a download whose hash differs. Not run by the tests
(no network there).
"""

import pathlib


BASE_URL = "https://engineering.case.edu/sites/default/files/{number}.mat"

# CWRU number -> (sub-folder, file name used in this project, sha256): the 41 records the
# experiments read (`experiments/cwru_diagnosis.py`: `DATA/cwru/*/*.mat`)
CWRU_REGISTRY = {
    97: ("normal_baseline", "normal_0_97.mat",
         "16bf48babcf1c7ac224bc1a81cd9eafdb27e42d5cf559761907e067e8eeadf3c"),
    105: ("12k_drive_end", "12k_Drive_End_IR007_0_105.mat",
         "f80b0ea04fd06b372a0eaec7c056543ea37e4bb4727a5b173d2a5bacd2aa9cab"),
    106: ("12k_drive_end", "12k_Drive_End_IR007_1_106.mat",
         "e5cec7cdd138e6cd1deb9ed8634e5aaa9bc1bd7094ddc075bff606580eb6e883"),
    107: ("12k_drive_end", "12k_Drive_End_IR007_2_107.mat",
         "111ba8996a115684661a13c913bd74d8029a59294492f88aec7b03e175fdd388"),
    108: ("12k_drive_end", "12k_Drive_End_IR007_3_108.mat",
         "d415f0e65128bfa0b118c2051c988fb0dc6ce3e4c8aa45fdc5ad1d0967462e7d"),
    118: ("12k_drive_end", "12k_Drive_End_B007_0_118.mat",
         "b00628f8dd8d1d930af77fa465d1e5cdb385fe259489053f91f3680bda7f640e"),
    119: ("12k_drive_end", "12k_Drive_End_B007_1_119.mat",
         "bc72d9df7668219e004a0f711232b23ec0aed393eb9bd8f9f5483426f6b51330"),
    120: ("12k_drive_end", "12k_Drive_End_B007_2_120.mat",
         "e0b7a584c49af52335ff0904a97d4afcf02d045625c582de63a7c85ce10b489c"),
    121: ("12k_drive_end", "12k_Drive_End_B007_3_121.mat",
         "52f686e984ba8e9b04a047a57416271cdb322cee57ee105dce58926a24b966cb"),
    130: ("12k_drive_end", "12k_Drive_End_OR007@6_0_130.mat",
         "35a095307d0971477049b343a1b5981dde465a58fb7f233ad89b035068c1717d"),
    131: ("12k_drive_end", "12k_Drive_End_OR007@6_1_131.mat",
         "7883f7b83beadc54b2f301767f9145ce07055707182fb0278fdf0a6bb53ce3cb"),
    132: ("12k_drive_end", "12k_Drive_End_OR007@6_2_132.mat",
         "17a69ed5d2270b42532e678e35bbe2fa04a2cc413cf2bf9e88c7692de8662d18"),
    133: ("12k_drive_end", "12k_Drive_End_OR007@6_3_133.mat",
         "53f076cb0d905cf46bffaee7736abce8224ffed777deed03c0c863d762a90c71"),
    144: ("12k_drive_end_or_3_12", "12k_Drive_End_OR007@3_0_144.mat",
         "f1f51d8c3b66e90fcdd8de15be95c2d4d3e9bac018dbba57f3006e930eec6b22"),
    145: ("12k_drive_end_or_3_12", "12k_Drive_End_OR007@3_1_145.mat",
         "2ea3b3e021ec0024a6b85573035e4ca76856180c875fed7740a2ee7216ad84a2"),
    146: ("12k_drive_end_or_3_12", "12k_Drive_End_OR007@3_2_146.mat",
         "1be984f637243ce8e0bf801a6a82b0b024abd6d0f71aa9d759330ccc898d7b7b"),
    147: ("12k_drive_end_or_3_12", "12k_Drive_End_OR007@3_3_147.mat",
         "cb8a4440866359a664200b5cf774c567accdbf12a56a4854d137a4638cfe43fb"),
    156: ("12k_drive_end_or_3_12", "12k_Drive_End_OR007@12_0_156.mat",
         "d6ebef8850c114f136018381f6d3fa1c700073a784fffac72c0c8a3e21a227e3"),
    158: ("12k_drive_end_or_3_12", "12k_Drive_End_OR007@12_1_158.mat",
         "9ca1d5954e2ab970d3e8e87d069a1a468151f177071b4b7dc6f9ca1acfd0dfcd"),
    159: ("12k_drive_end_or_3_12", "12k_Drive_End_OR007@12_2_159.mat",
         "a0544e211cda781e06c70a29fbbc34ff871625dd9929917cfb5367b8bc59d236"),
    160: ("12k_drive_end_or_3_12", "12k_Drive_End_OR007@12_3_160.mat",
         "e3385b0ba00274a35405205622b9513cbd0b2a3e62116d50adf477a1def0e8d2"),
    209: ("12k_drive_end", "12k_Drive_End_IR021_0_209.mat",
         "9f723d6d9d2eba714c6dc50f99321dffa73d8b1e4d3605675b2c2251511eff80"),
    210: ("12k_drive_end", "12k_Drive_End_IR021_1_210.mat",
         "596692397e77e129a00f7b7a61c4c3ffd6c7a59979b89039e7f70a7431cce1c7"),
    211: ("12k_drive_end", "12k_Drive_End_IR021_2_211.mat",
         "8296a02ee489c2d16cbd9fc278ca2e29b22475cec70ebe840558c78b6b743dc1"),
    212: ("12k_drive_end", "12k_Drive_End_IR021_3_212.mat",
         "bfe13761f545a26b217db897a12d27e16fec74306aa86ade8dbdc8ebe587c253"),
    222: ("12k_drive_end", "12k_Drive_End_B021_0_222.mat",
         "fcc0ee740fa123b1f4683f555458891719efb2857afd9fdee63e8fde0ed14469"),
    223: ("12k_drive_end", "12k_Drive_End_B021_1_223.mat",
         "7287410fd2217e3b332c5ab4732a68963be046d7d17bd40efa41cabe6a0514e5"),
    224: ("12k_drive_end", "12k_Drive_End_B021_2_224.mat",
         "8a16894c2ff4d6bcdb9f4c345c0d5f13737b3bd6d15015d6b566c86e7a3ee7b7"),
    225: ("12k_drive_end", "12k_Drive_End_B021_3_225.mat",
         "ece92fa141af03473fdfca80d00d9112472a20340224514e79979c6ddc97a6cf"),
    234: ("12k_drive_end", "12k_Drive_End_OR021@6_0_234.mat",
         "ebcbdb96612e8085bbdbf81f0e5e8e8a8d1a693d1ec559c4894f7792771aa9b2"),
    235: ("12k_drive_end", "12k_Drive_End_OR021@6_1_235.mat",
         "667e4bf1f213f92d10dca71d494ad002d8fd22bfd8004b31a4c71ccf0d764b66"),
    236: ("12k_drive_end", "12k_Drive_End_OR021@6_2_236.mat",
         "c411d6d9826cba8073430555dc833e05fcbe4c38535f3eb7f03c525ea6797589"),
    237: ("12k_drive_end", "12k_Drive_End_OR021@6_3_237.mat",
         "233d1edb2daa963658369119e389e30f02aca551dd7bb028ab33e7ba63edfd20"),
    246: ("12k_drive_end_or_3_12", "12k_Drive_End_OR021@3_0_246.mat",
         "9e02c5e5785f51cc9a60bf31ccb14e6869ff7d452e4aedefa325aa8a6d9da4e9"),
    247: ("12k_drive_end_or_3_12", "12k_Drive_End_OR021@3_1_247.mat",
         "83ed7f952bd0e1c412ca490e1757a36c4f91ffdef75ce359daaeec4a5b0466fa"),
    248: ("12k_drive_end_or_3_12", "12k_Drive_End_OR021@3_2_248.mat",
         "d3418e8f9884493548bdddb5406f84a4fd0e73ec153b8f3dfd4633525685ff10"),
    249: ("12k_drive_end_or_3_12", "12k_Drive_End_OR021@3_3_249.mat",
         "2468c6faf7d93483ffba1f2a10b17820f024d5a34037256e7ee38dfde541e974"),
    258: ("12k_drive_end_or_3_12", "12k_Drive_End_OR021@12_0_258.mat",
         "0b9c84acca45c3ee6ecbd697eb186a903293809625fda231a18da8c588e34383"),
    259: ("12k_drive_end_or_3_12", "12k_Drive_End_OR021@12_1_259.mat",
         "7d9f99e3a85d10d9c9548d09a2990f5dd35dd8a634d2f71ac1192a03ffadf1f2"),
    260: ("12k_drive_end_or_3_12", "12k_Drive_End_OR021@12_2_260.mat",
         "75b92225df9bdc8053809d9732fec4a5eac27e770bb78f9796998f8b7f6a15df"),
    261: ("12k_drive_end_or_3_12", "12k_Drive_End_OR021@12_3_261.mat",
         "d89e31d7ba9f08e183e9acdea10f814a89837e38e6762a7dde4d871a976437a1"),
}


def fetch_cwru(number: int, folder="~/.cache/jaxbearing/cwru") -> pathlib.Path:
    """Download CWRU record `number` into `folder`, verify its sha256, and return the local
    path (named so that `load_cwru` knows its rate). `number` is the Bearing Data Center's
    file number (105 is IR007 at 0 hp, 130 OR007@6 at 0 hp, 97 the 0 hp normal baseline);
    the 41 known, with their checksums, are `jaxbearing.data._download.CWRU_REGISTRY`, and
    each record's project name ends in its number."""
    import pooch

    if number not in CWRU_REGISTRY:
        raise ValueError(f"no checksum known for CWRU record {number}; known: "
                         f"{sorted(CWRU_REGISTRY)}")
    _, name, sha = CWRU_REGISTRY[number]
    path = pooch.retrieve(BASE_URL.format(number=number), known_hash=f"sha256:{sha}",
                          fname=name, path=pathlib.Path(folder).expanduser(),
                          progressbar=False)
    return pathlib.Path(path)


def fetch_cwru_set(root="~/.cache/jaxbearing/data") -> pathlib.Path:
    """Download every record of `CWRU_REGISTRY` (41 files, 116 MB) into
    `root/cwru/<sub-folder>/`, the layout of `shared/data`, and return `root`: the folder
    the experiments take as `--data` (or `$JAXBEARING_DATA`). Files already there with the
    right checksum are not downloaded again."""
    root = pathlib.Path(root).expanduser()
    for number, (sub, _, _) in CWRU_REGISTRY.items():
        fetch_cwru(number, root / "cwru" / sub)
    return root
