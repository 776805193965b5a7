#!/usr/bin/env python3
"""Self time by block of one pass traced by `wtmvs_wtmvsnet_bench --trace FILE`.

    tests/bench/trace_summary.py FILE [ROWS]

Prints, for the forward (F) and backward (B) parts of the pass, the self
time (an operator's span less its children's) charged to each of the
network's named scopes (wtmvs::fpn, wtmvs::stage2/wtmvs::regularizer, ...),
then the shares of kinds of operator (MKL's matrix products, convolutions,
the project's attention and warp / mean kernels, norms, the rest of ATen's
element-wise ops, copies and reductions), then the ROWS (default 40)
largest (part, block, operator) entries, then what is live when the
allocator's running total peaks (the trace's [memory] events), by the
(part, block, operator) that allocated it. A
backward operator runs under autograd's "evaluate_function: <Node>"; the
node's sequence number is that of the forward operator that made it, whose
scope is the block charged. Custom autograd functions' nodes carry none and
are listed under "(backward, no sequence number)".
"""
import bisect
import collections
import json
import sys

SKIP_SCOPES = ('wtmvs::small_head_attention', 'wtmvs::warped_group_correlation',
               'wtmvs::group_wise_correlation', 'wtmvs::onednn_matmul')  # kernels' own names, not blocks
EVALUATE = 'autograd::engine::evaluate_function'


def kind(name):
    """The kind of operator an event's self time is counted under."""
    if name in ('aten::mm', 'aten::bmm', 'aten::addmm', 'wtmvs::onednn_matmul', 'mkldnn::_linear_pointwise'):
        return 'matrix products (MKL, oneDNN)'
    if 'convolution' in name or 'mkldnn' in name or 'conv_transpose' in name or 'slow_conv' in name:
        return 'convolutions (oneDNN, ATen)'
    if 'SmallHead' in name or name == 'wtmvs::small_head_attention':
        return "the project's attention"
    if 'WarpedCorrelation' in name or 'FusedWarp' in name or name == 'wtmvs::warped_group_correlation':
        return "the project's warp / mean kernels"
    if 'batch_norm' in name or 'layer_norm' in name:
        return 'norms'
    if name.startswith('wtmvs::') or name.startswith(EVALUATE):
        return 'scopes, autograd engine'
    return 'other ATen (element-wise, copies, reductions)'


def main():
    trace = json.load(open(sys.argv[1]))
    rows = int(sys.argv[2]) if len(sys.argv) > 2 else 40
    events = [e for e in trace['traceEvents']
              if e.get('ph') == 'X' and e.get('cat') in ('cpu_op', 'user_annotation')]
    by_thread = collections.defaultdict(list)
    for e in events:
        by_thread[e['tid']].append(e)
    block_of_sequence = {}
    for thread_events in by_thread.values():
        thread_events.sort(key=lambda e: (e['ts'], -e['dur']))
        stack = []
        for e in thread_events:
            while stack and stack[-1]['ts'] + stack[-1]['dur'] <= e['ts'] + 1e-3:
                stack.pop()
            e['_children'] = 0.0
            if stack:
                stack[-1]['_children'] += e['dur']
            names = [s['name'] for s in stack] + [e['name']]
            nodes = [s for s in stack + [e] if s['name'].startswith(EVALUATE)]
            if nodes:
                e['_part'] = 'B'
                e['_sequence'] = nodes[0]['args'].get('Sequence number')
                e['_node'] = nodes[0]['name'].split(': ')[-1]
            else:
                e['_part'] = 'F'
            scopes = [n.replace('wtmvs::', '') for n in names if n.startswith('wtmvs::') and n not in SKIP_SCOPES]
            e['_scope'] = '/'.join(scopes) or '(none)'
            sequence = e['args'].get('Sequence number')
            if e['_part'] == 'F' and sequence is not None and sequence not in block_of_sequence:
                block_of_sequence[sequence] = e['_scope']
            stack.append(e)
    blocks = collections.Counter()
    operators = collections.Counter()
    kinds = collections.Counter()
    for e in events:
        self_us = e['dur'] - e['_children']
        if e['_part'] == 'B':
            block = block_of_sequence.get(e['_sequence'], '(backward, no sequence number)')
            name = e['_node'] + ': ' + e['name']
        else:
            block, name = e['_scope'], e['name']
        blocks[(e['_part'], block)] += self_us
        kinds[kind(e['name'])] += self_us
        operators[(e['_part'], block, name)] += self_us
    total = sum(blocks.values())
    print('self time of the pass: %.0f ms' % (total / 1e3))
    for (part, block), us in blocks.most_common():
        if us > 0.002 * total:
            print('%s %-40s %8.1f ms %5.1f %%' % (part, block, us / 1e3, 100 * us / total))
    print()
    for name, us in kinds.most_common():
        print('%-46s %8.1f ms %5.1f %%' % (name, us / 1e3, 100 * us / total))
    print()
    for (part, block, name), us in operators.most_common(rows):
        print('%s %-32s %-72s %8.1f ms' % (part, block, name[:72], us / 1e3))
    print_memory_peak(trace, events, block_of_sequence, rows)


def print_memory_peak(trace, events, block_of_sequence, rows):
    """Live allocations at the peak of the allocator's total, by allocator."""
    memory = sorted((e for e in trace['traceEvents'] if e.get('name') == '[memory]'), key=lambda e: e['ts'])
    if not memory:
        return
    live, peak_total, peak_live, peak = {}, -1, {}, None
    for m in memory:
        args = m['args']
        if args['Bytes'] > 0:
            live[args['Addr']] = m
        else:
            live.pop(args['Addr'], None)
        if args.get('Total Allocated', 0) > peak_total:
            peak_total, peak_live, peak = args['Total Allocated'], dict(live), m
    by_start = sorted(events, key=lambda e: e['ts'])
    starts = [e['ts'] for e in by_start]

    def allocator(ts, tid):
        """The innermost operator of thread tid running at ts."""
        best = None
        for e in reversed(by_start[:bisect.bisect_right(starts, ts)]):
            if e['tid'] == tid and e['ts'] + e['dur'] >= ts and (best is None or e['dur'] < best['dur']):
                best = e
            if ts - e['ts'] > 60e6:
                break
        return best

    owners = collections.Counter()
    for m in peak_live.values():
        e = allocator(m['ts'], m['tid'])
        if e is None:
            key = ('-', '(before the pass)', '')
        elif e['_part'] == 'B':
            key = ('B', block_of_sequence.get(e['_sequence'], '(backward, no sequence number)'), e['name'])
        else:
            key = ('F', e['_scope'], e['name'])
        owners[key] += m['args']['Bytes']
    at = allocator(peak['ts'], peak['tid'])
    print()
    print('live at the peak of the allocator: %.0f MB (during %s %s)' %
          (peak_total / 1e6, at['_part'] if at else '-', at['_scope'] if at else '(before the pass)'))
    for (part, block, name), size in owners.most_common(rows):
        print('%s %-32s %-40s %8.1f MB' % (part, block, name[:40], size / 1e6))


if __name__ == '__main__':
    main()
