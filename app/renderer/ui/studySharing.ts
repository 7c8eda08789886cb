/**
 * The Study section's share of the session: the open study's identity, the offer to fetch the
 * session's study when this window has another (or none), the transfer's progress and ETA, the
 * "serve this study" setting (local, so a viewer may change it too), and the studies kept on
 * this machine, each removable.
 */
import { describeStudy, type StudyIdentity } from '../../shared/study/identity.ts';
import type { StudyShare } from '../collab/studyShare.ts';
import { KEPT_PREFIX, listKept, removeKept } from '../study/studyLibrary.ts';
import { checkbox, el } from '../dom/dom.ts';

const mb = (b: number) => `${(b / 1e6).toFixed(1)} MB`;

export function createStudySharing(opts: { go(study: string): void }) {
  const identity = el('p', { id: 'study-identity', class: 'hint' }, '');
  const offer = el('div', { id: 'study-offer', role: 'alert' });
  offer.hidden = true;
  const transfer = el('output', { id: 'study-transfer', 'aria-live': 'polite' }, '');
  let share: StudyShare | null = null;
  const serve = checkbox('Serve this study to the session’s peers', true, (on) =>
    share?.setServing(on),
  );
  serve.input.dataset.reads = ''; // a local setting: a viewer may serve too
  serve.root.hidden = true;
  const kept = el('ul', { id: 'kept-studies', 'aria-label': 'Studies kept on this machine' });
  const keptTitle = el('p', { class: 'hint' }, 'Kept on this machine (fetched from sessions):');
  keptTitle.hidden = true;

  async function listKeptStudies() {
    const all = await listKept().catch(() => []);
    keptTitle.hidden = all.length === 0;
    kept.replaceChildren(
      ...all.map((k) => {
        const open = el('button', { type: 'button', 'data-reads': '' }, 'Open');
        open.disabled = !k.complete;
        open.addEventListener('click', () => opts.go(`${KEPT_PREFIX}${k.identity.id}`));
        const remove = el('button', { type: 'button', 'data-reads': '' }, 'Remove');
        remove.addEventListener('click', () => {
          remove.disabled = true;
          void removeKept(k.identity.id).then(listKeptStudies, listKeptStudies);
        });
        return el(
          'li',
          { 'data-study': k.identity.id },
          `${describeStudy(k.identity)}${k.complete ? '' : ' · incomplete'} `,
          open,
          remove,
        );
      }),
    );
  }
  void listKeptStudies();

  function showTransfer() {
    if (!share) return;
    const s = share.status();
    if (s.state === 'idle') return void (transfer.textContent = '');
    const dropped = s.dropped.length
      ? ` · ${s.dropped.length} peer${s.dropped.length > 1 ? 's' : ''} dropped (${s.dropped.at(-1)!.why})`
      : '';
    const declined = s.declined ? ` · ${s.declined} declined to serve` : '';
    if (s.state === 'refused') transfer.textContent = `Not fetched: ${s.error}`;
    else if (s.state === 'looking')
      transfer.textContent = `Looking for a peer that has the study…${declined}${dropped}`;
    else if (s.state === 'fetching') {
      const eta = s.etaSeconds === null ? '' : ` · about ${Math.ceil(s.etaSeconds)} s left`;
      transfer.textContent =
        `Fetching from ${s.peers} peer${s.peers === 1 ? '' : 's'}: ${mb(s.bytesDone)} of ` +
        `${mb(s.bytesTotal)} · ${mb(s.bytesPerSecond)}/s${eta}${declined}${dropped}`;
    } else {
      const secs = ((s.doneAt! - s.startedAt!) / 1000).toFixed(1);
      transfer.textContent =
        `Fetched ${mb(s.bytesTotal)} from the session’s peers in ${secs} s, every file ` +
        `verified against the invite${s.kept ? '; kept on this machine' : ''}${dropped}`;
      if (s.kept) void listKeptStudies();
    }
    transfer.dataset.state = s.state;
  }

  return {
    nodes: [identity, offer, serve.root, transfer, keptTitle, kept],
    /** Show the open study's identity and the share's state from now on. */
    attach(s: StudyShare, open: StudyIdentity) {
      share = s;
      identity.textContent = `Package ${describeStudy(open)}`;
      serve.input.checked = s.serving();
      serve.root.hidden = false;
      s.on(showTransfer);
      showTransfer();
    },
    /** Tell the user which study the session reviews; resolves true to fetch it. */
    offer(want: StudyIdentity, why: string, budgetBytes: number): Promise<boolean> {
      offer.hidden = false;
      const fetch = el(
        'button',
        { type: 'button', id: 'study-fetch' },
        'Fetch it from the session’s peers',
      );
      const leave = el(
        'button',
        { type: 'button' },
        'Review this window’s study without the session',
      );
      const tooBig = want.bytes > budgetBytes;
      fetch.disabled = tooBig;
      offer.replaceChildren(
        el('p', {}, `This session reviews study ${describeStudy(want)}. ${why}`),
        el(
          'p',
          { class: 'hint' },
          tooBig
            ? `It is larger than the ${mb(budgetBytes)} this window may keep: it cannot be fetched here.`
            : 'Every byte is checked against the invite before it is used; nothing passes through a server unsealed.',
        ),
        fetch,
        leave,
      );
      return new Promise((ok) => {
        fetch.addEventListener('click', () => {
          offer.hidden = true;
          ok(true);
        });
        leave.addEventListener('click', () => {
          offer.hidden = true;
          ok(false);
        });
      });
    },
    /** Share the transfer's state while the study is being fetched (before `attach`). */
    watch(s: StudyShare) {
      share = s;
      s.on(showTransfer);
    },
  };
}
