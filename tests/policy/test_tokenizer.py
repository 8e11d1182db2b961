import random
import string

import numpy as np

from lerobot_scvla.policy.text import pose_text, prompts
from lerobot_scvla.policy.tokenizer import TOKENIZER_FILE, WordTokenizer, default_vocabulary

# The default vocabulary's fingerprint. If it changes, old checkpoints still load their own saved vocabulary,
# but a fresh policy's ids differ: update it deliberately (it follows the prompt templates' words).
GOLDEN_FINGERPRINT = "239316d32611b9729d203875390d1e0c2fa7b5045b228b55b550f4dd19796fbc"


def test_vocabulary_is_deterministic_and_has_single_token_bins():
    tok = WordTokenizer.default()
    assert default_vocabulary() == list(tok.tokens)
    assert WordTokenizer.default().fingerprint == tok.fingerprint == GOLDEN_FINGERPRINT
    for b in range(pose_text.BIN_MIN, pose_text.BIN_MAX + 1):
        assert len(tok.encode(str(b))) == 1
    for word in ("yes", "no", "position", "rotation", "both", "gripper"):
        assert len(tok.encode(word)) == 1


def test_round_trip_any_string():
    tok = WordTokenizer.default()
    rng = random.Random(0)
    alphabet = string.printable + "äöüßé漢字😀—"
    for _ in range(200):
        text = "".join(rng.choice(alphabet) for _ in range(rng.randint(0, 40)))
        assert tok.decode(tok.encode(text)) == text
    for task in ("open the drawer", "Open The StorageFurniture drawer #3", "öffne die Tür"):
        assert tok.decode(tok.encode(task)) == task


def test_answers_tokenize_the_same_whole_or_in_pieces():
    tok = WordTokenizer.default()
    rng = np.random.default_rng(0)
    for _ in range(50):
        bins = rng.integers(pose_text.BIN_MIN, pose_text.BIN_MAX + 1, size=9)
        pieces = [text for _, text in pose_text.pose_answer_pieces(bins)]
        whole = tok.encode(pose_text.render_pose_answer(bins))
        assert [i for ids in tok.encode_pieces(pieces) for i in ids] == whole
        # A quoted pose in a prompt uses the same bin tokens as the answer.
        phrase = tok.encode(prompts.render_detect_prompt("open the drawer", bins))
        for b in bins:
            assert tok.encode(str(int(b)))[0] in phrase


def test_templates_are_mostly_single_tokens():
    tok = WordTokenizer.default()
    text = prompts.render_correct_prompt("open the drawer", [0] * 9, 1, [1] * 9)
    ids = tok.encode(text)
    assert len(ids) < len(text) / 2.5  # words, not characters
    assert tok.unk_id not in ids


def test_save_load_identical(tmp_path):
    tok = WordTokenizer.default()
    path = tok.save(tmp_path)
    assert path.name == TOKENIZER_FILE
    loaded = WordTokenizer.load(tmp_path)
    assert loaded.tokens == tok.tokens and loaded.fingerprint == tok.fingerprint
    text = prompts.render_cause_prompt("open the door", [5] * 9)
    assert loaded.encode(text) == tok.encode(text)


def test_every_generated_task_encodes_word_by_word():
    """Each task the 30 procedural generators produce is one token per word (no character fallback)."""
    from lerobot_scvla.categories import ALL_CATEGORIES
    from lerobot_scvla.scenes import SceneKey
    from lerobot_scvla.sim.spec import make_scene_spec

    tok = WordTokenizer.default()
    tasks = {
        make_scene_spec(SceneKey(category, split, 0, i), (32, 32)).task
        for category in ALL_CATEGORIES
        for split in ("train", "test")
        for i in range(12)
    }
    assert len(tasks) >= 15
    for task in tasks:
        assert len(tok.encode(task)) == len(task.split()), task  # one token per word (with its space)
