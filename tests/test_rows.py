import numpy as np
from schemalang.solver.merge import merge_datasets
from schemalang.solver.rows import (
    OUTSIDE_TYPE,
    UNSEEN_TYPE,
    RowStore,
    Window,
    count_keys,
    counted_in,
)

from schemalang.agent.collect import add_transitions, new_row_store, transitions, vocabulary_of

# a 1 x 4 world with attributes [empty, a, b]
EMPTY, A, B = 0, 1, 2


def world(*cells: str) -> np.ndarray:
    state = np.zeros((3, 1, len(cells)), dtype=bool)
    for col, cell in enumerate(cells):
        state[{"-": EMPTY, "a": A, "b": B}[cell], 0, col] = True
    return state


def store() -> RowStore:
    return RowStore(3, np.zeros(3, dtype=bool), Window(radius=1), full_every=1)


def test_window_shape_with_arms():
    drow, dcol = Window(radius=1, arm_x=3, arm_y=2).offsets()
    cells = set(zip(drow.tolist(), dcol.tolist(), strict=True))
    assert len(cells) == 9 + 4 + 2
    assert {(0, 3), (0, -3), (2, 0), (-2, 0)} <= cells and (1, 2) not in cells
    assert Window(radius=1, arm_x=3).reach == 3


def test_the_narrow_window_comes_first_and_the_wide_one_adds_a_rectangle():
    window = Window(radius=1, arm_x=3, wide_x=2, wide_y=1)
    drow, dcol = window.offsets()
    cells = list(zip(drow.tolist(), dcol.tolist(), strict=True))
    narrow = set(cells[: window.narrow_size])
    assert narrow == set(zip(*Window(radius=1, arm_x=3).offsets(), strict=True))
    assert set(cells[window.narrow_size :]) == {(r, c) for r in (-1, 0, 1) for c in (-2, 2)} - {
        (0, -2),
        (0, 2),
    }
    assert len(cells) == len(set(cells)) and window.reach == 3


def test_only_object_parts_see_the_wide_window():
    wide_b = np.array([False, False, True])  # b is a part of an object
    rows = RowStore(3, np.zeros(3, dtype=bool), Window(radius=0, wide_x=3), 1, wide_b)
    rows.start_episode(world("b", "-", "-", "a"))
    rows.add(0, world("b", "-", "-", "a"), 0)
    data = rows.dataset()
    drow, dcol = data.window.offsets()
    far_right = np.flatnonzero((drow == 0) & (dcol == 3))[0]
    b_row = np.flatnonzero(data.current(B))[0]
    a_row = np.flatnonzero(data.current(A))[0]
    windows = data.windows.full()
    assert data.type_attrs[windows[b_row, far_right], A]  # b sees a three cells away
    assert (windows[a_row, data.window.narrow_size :] == UNSEEN_TYPE).all()
    # only b's rows keep their wide part
    assert data.windows.wide_row[b_row] >= 0 and data.windows.wide_row[a_row] == -1
    assert not data.type_attrs[UNSEEN_TYPE].any()


def test_identical_rows_merge_and_count_their_outcomes():
    rows = store()
    rows.start_episode(world("a", "-", "-", "-"))
    for _ in range(3):  # the same transition three times (each time from the same frame)
        rows.start_episode(world("a", "-", "-", "-"))
        rows.add(0, world("-", "a", "-", "-"), 0)
    data = rows.dataset()
    assert data.transitions == 3 and data.occurrences == 12
    assert data.n_rows == 4  # four distinct windows, each seen three times
    assert data.outcome_count.sum() == 12
    label, clear, contradictory = data.labels(A)
    centre_has_a = data.current(A)
    assert contradictory == 0 and clear.all()
    assert label.sum() == 1 and not label[centre_has_a].any()  # a moved away from its cell


def test_counting_keys_in_batches_gives_the_counts_of_all_of_them_at_once():
    rng = np.random.default_rng(1)
    keys, counts = np.zeros(0, np.int64), np.zeros(0, np.int64)
    seen = []
    for batch in range(60):  # batches that repeat keys, within and across, and fresh ones
        more = rng.integers(0, 400 if batch % 3 else 10**12, size=int(rng.integers(0, 200)))
        seen.append(more)
        keys, counts = counted_in(keys, counts, more)
        everything = np.concatenate(seen)
        expected = count_keys(everything, np.ones(everything.size, np.int64))
        assert np.array_equal(keys, expected[0]) and np.array_equal(counts, expected[1])
        assert keys.dtype == np.int64 and counts.dtype == np.int64


def test_contradictions_take_the_majority_and_ties_are_dropped():
    rows = store()
    outcomes = [world("-", "a", "-", "-")] * 2 + [world("a", "-", "-", "-")]
    for next_state in outcomes:
        rows.start_episode(world("a", "-", "-", "-"))
        rows.add(0, next_state, 0)
    rows.start_episode(world("-", "-", "b", "-"))
    rows.add(1, world("-", "-", "b", "-"), 0)
    rows.start_episode(world("-", "-", "b", "-"))
    rows.add(1, world("-", "-", "-", "b"), 0)
    data = rows.dataset()
    label, clear, contradictory = data.labels(A)
    centre_a = np.flatnonzero(data.current(A))
    # a left its cell twice and stayed once: the majority label is "off", and it is clear
    assert len(centre_a) == 1 and clear[centre_a[0]] and not label[centre_a[0]]
    _, clear_b, contradictory_b = data.labels(B)
    b_rows = np.flatnonzero(data.current(B))
    assert not clear_b[b_rows].any()  # one "stays", one "moves": a tie, dropped
    assert contradictory >= 1 and contradictory_b >= 1
    # every row that sees a change was followed by two cell types: a's majority is a change,
    # b's ties are not
    assert (data.changes() > 0).tolist() == [True, True, False]


def test_unpredictable_steps_make_no_rows_and_are_counted():
    rows = store()
    rows.start_episode(world("a", "-", "-", "-"))
    rows.add(0, world("-", "-", "-", "a"), 0, predictable=False)
    rows.add(0, world("-", "-", "a", "-"), 0)
    data = rows.dataset()
    assert data.excluded_steps == 1 and data.transitions == 1


def test_beyond_the_screen_is_its_own_cell_type():
    rows = store()
    rows.start_episode(world("a", "-", "-", "-"))
    rows.add(0, world("a", "-", "-", "-"), 1)
    data = rows.dataset()
    assert (
        data.windows.full() == OUTSIDE_TYPE
    ).any()  # the top and bottom rows, and the row's ends
    assert not data.type_attrs[OUTSIDE_TYPE].any()
    assert data.step_rewards.tolist() == [1] and len(data.bags) == 1


def _same_dataset(x, y, same_order: bool = True) -> None:
    """Equal datasets; with ``same_order`` False, up to the numbering of the rows."""
    assert np.array_equal(x.type_attrs, y.type_attrs)
    assert np.array_equal(x.step_rewards, y.step_rewards)
    assert (x.transitions, x.occurrences, x.excluded_steps, x.masked_cells) == (
        y.transitions,
        y.occurrences,
        y.excluded_steps,
        y.masked_cells,
    )
    keys = []
    for d in (x, y):
        rows = np.concatenate([d.windows.full(), d.actions[:, None].astype(np.uint16)], axis=1)
        keys.append([r.tobytes() for r in rows])
    if same_order:
        assert keys[0] == keys[1]
    assert sorted(keys[0]) == sorted(keys[1])
    for name in ("outcome", "bags", "quiet"):
        seen = []
        for d, k in zip((x, y), keys, strict=True):
            if name == "outcome":
                row_keys = [k[r] for r in d.outcome_row.tolist()]
                outcomes = zip(row_keys, d.outcome_type, d.outcome_count, strict=True)
                seen.append(sorted(outcomes))
            elif name == "bags":
                seen.append([sorted(k[r] for r in bag) for bag in d.bags])
            else:
                seen.append(sorted(k[r] for r in np.flatnonzero(d.quiet_rows)))
        assert seen[0] == seen[1], name


def test_merged_streams_equal_one_store_that_saw_them_in_turn():
    vocabulary = vocabulary_of("mini")
    streams = [list(transitions("mini", 400, 5, "explore", stream=i)) for i in range(3)]
    parts = []
    for stream in streams:
        part = new_row_store(vocabulary)
        add_transitions(part, stream)
        parts.append(part.dataset())
    one = new_row_store(vocabulary)
    for stream in streams:
        add_transitions(one, stream)  # each stream starts an episode
    merged = merge_datasets(parts)
    # a frame's new rows are numbered in the order of their cell type ids, which a later part
    # numbered its own way: the same rows, in another order
    _same_dataset(merged, one.dataset(), same_order=False)
    # the later streams met rows and cell types the first had already numbered
    assert merged.n_rows < sum(p.n_rows for p in parts)
    assert len(merged.type_attrs) < sum(len(p.type_attrs) for p in parts)


def test_collecting_in_parallel_gives_the_same_rows(monkeypatch):
    import schemalang.agent.collect as collect

    monkeypatch.setattr(collect, "CHUNK_FRAMES", 300)
    serial = collect.collect_rows("mini", 700, 2, "explore", workers=1)
    parallel = collect.collect_rows("mini", 700, 2, "explore", workers=2)
    _same_dataset(serial, parallel)
    assert serial.transitions + serial.excluded_steps == 700


def test_kept_streams_give_a_later_collection_of_them_its_rows(monkeypatch, tmp_path):
    """A stream cache keeps the first streams of a collection; a shorter collection of the
    same seed then reads them instead of playing them, with the rows it would have played."""
    import schemalang.agent.collect as collect

    monkeypatch.setattr(collect, "CHUNK_FRAMES", 200)
    cache = collect.StreamCache(tmp_path / "streams", 2)
    full = collect.collect_rows("mini", 700, 4, "explore", workers=2, cache=cache)
    _same_dataset(full, collect.collect_rows("mini", 700, 4, "explore", workers=2))
    assert len(list(cache.folder.glob("*.npz"))) == 2  # streams 0 and 1, not 2 or the last
    fresh = [collect.collect_rows("mini", n, 4, "explore") for n in (200, 400)]

    def not_played(*args, **kwargs):
        raise AssertionError("a kept stream was played again")

    monkeypatch.setattr(collect, "_collect_stream", not_played)
    for n, rows in zip((200, 400), fresh, strict=True):
        _same_dataset(collect.collect_rows("mini", n, 4, "explore", cache=cache), rows)


def test_a_row_buffer_pickles_its_rows_only_and_grows_on():
    import pickle

    from schemalang.solver.windows import RowBuffer

    buffer = RowBuffer(3)
    buffer.append(np.arange(12).reshape(4, 3))
    data = pickle.dumps(buffer)
    assert len(data) < 1000  # not the chunk's 64 MB
    again = pickle.loads(data)
    again.append(np.ones((2, 3)))
    assert again.array().tolist() == np.arange(12).reshape(4, 3).tolist() + [[1, 1, 1]] * 2


def test_rewarded_steps_keep_their_rows_and_unrewarded_ones_only_which_rows():
    rows = store()
    for frame, reward in (("b---", 0), ("aaaa", 1), ("bb--", 0)):
        rows.start_episode(world(*frame))  # every cell makes its row
        rows.add(0, world(*frame), reward)
    data = rows.dataset()
    assert data.step_rewards.tolist() == [1] and len(data.bags) == 1
    # "aaaa" has three distinct windows; "b---" and "bb--" six (one in common), none of them
    # the rewarded frame's
    assert len(data.bags[0]) == 3 and data.quiet_rows.sum() == 6 and data.n_rows == 9
    assert not data.quiet_rows[data.bags[0]].any()


def test_a_dataset_file_round_trips_and_a_file_with_a_bag_per_step_still_loads(tmp_path):
    from schemalang.agent.dataset_file import load_dataset, save_dataset

    data = collect_rows_of_a_few_frames()
    assert len(data.bags) > 0 and data.quiet_rows.any()
    save_dataset(data, tmp_path / "new.npz")
    _same_dataset(load_dataset(tmp_path / "new.npz"), data)
    # the older format: a bag for every step, the unrewarded ones included
    with np.load(tmp_path / "new.npz") as saved:
        arrays = {k: saved[k] for k in saved.files if k != "quiet_rows"}
    bags = [*data.bags, np.flatnonzero(data.quiet_rows)]
    arrays["bag_rows"] = np.concatenate(bags)
    arrays["bag_lengths"] = np.array([len(b) for b in bags])
    arrays["step_rewards"] = np.append(data.step_rewards, 0)
    np.savez(tmp_path / "old.npz", **arrays)
    _same_dataset(load_dataset(tmp_path / "old.npz"), data)


def collect_rows_of_a_few_frames():
    part = new_row_store(vocabulary_of("mini"))
    add_transitions(part, transitions("mini", 300, 1, "explore"))
    return part.dataset()


def test_columns_labels_and_feature_totals_match_their_definitions():
    from schemalang.solver.features import WindowFeatures

    data = collect_rows_of_a_few_frames()
    full = data.windows.full()
    assert data.windows.wide_row.min() < 0 <= data.windows.wide_row.max()  # both kinds of row
    for k in range(data.windows.size):
        assert np.array_equal(data.windows.column(k), full[:, k]), k
    attrs = data.type_attrs
    # the engine is stochastic: some rows were followed by both values (the counted path)
    assert any(data.labels(a)[2] > 0 for a in range(attrs.shape[1]))
    for a in range(attrs.shape[1]):
        on = attrs[data.outcome_type, a]
        yes = np.bincount(data.outcome_row[on], data.outcome_count[on], minlength=data.n_rows)
        no = np.bincount(data.outcome_row[~on], data.outcome_count[~on], minlength=data.n_rows)
        label, clear, contradictory = data.labels(a)
        assert np.array_equal(label, yes > no) and np.array_equal(clear, yes != no), a
        assert contradictory == ((yes > 0) & (no > 0)).sum(), a
        assert np.array_equal(data.current(a), attrs[full[:, data.centre], a]), a
        assert data.changes()[a] == (label[clear] != data.current(a)[clear]).sum(), a
    features = WindowFeatures(data.windows, data.actions, attrs, 3)
    per_cell = np.stack([attrs[full[:, k]].sum(axis=0) for k in range(data.windows.size)])
    expected = np.concatenate([per_cell.ravel(), np.bincount(data.actions, minlength=3)])
    assert np.array_equal(features.totals(), expected)
