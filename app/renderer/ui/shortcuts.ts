/**
 * The keyboard and mouse at a glance: `?` (or the header's button) opens a short list of every
 * shortcut the page has; Esc or `?` closes it. Written here once, next to nothing else: when a
 * binding changes, this list is the one place that names it.
 */
import { el } from '../dom/dom.ts';

const SHORTCUTS: readonly (readonly [string, string])[] = [
  ['Space', 'Play or pause the heart'],
  ['← / →', 'Previous or next phase'],
  ['Ctrl+Z', 'Undo your last change'],
  ['Ctrl+Shift+Z or Ctrl+Y', 'Redo'],
  ['Drag / right-drag / wheel', 'Orbit / pan / zoom the 3D view'],
  ['Click the device', 'Select it (then drag the gizmo)'],
  ['Arrows, Shift+↑/↓', 'Move the selected device (across, along the view)'],
  ['[ / ]', 'Tilt the selected device by 2°'],
  ['Esc', 'Release the device, stop measuring, close this list'],
  ['Click a slice / drag', 'Move the crosshair (the other slices follow)'],
  ['Shift + move over the 3D view', 'The crosshair follows the anatomy under the pointer'],
  ['Wheel or PageUp/PageDown on a slice', 'Step the slice through the volume'],
  ['Right-drag on a slice', 'Window (across) and level (up/down)'],
  ['?', 'Show or hide this list'],
];

export function createShortcuts(header: HTMLElement): { dispose(): void } {
  const rows = SHORTCUTS.map(([k, what]) =>
    el('tr', {}, el('th', {}, el('kbd', {}, k)), el('td', {}, what)),
  );
  const close = el('button', { type: 'button' }, 'Close');
  const dialog = el(
    'dialog',
    { id: 'shortcuts', 'aria-label': 'Keyboard shortcuts' },
    el('h2', {}, 'Keyboard and mouse'),
    el('table', {}, el('tbody', {}, ...rows)),
    close,
  );
  document.body.append(dialog);
  const button = el('button', { type: 'button', 'aria-keyshortcuts': '?' }, 'Shortcuts (?)');
  header.append(button);
  const toggle = () => (dialog.open ? dialog.close() : dialog.showModal());
  button.addEventListener('click', toggle);
  close.addEventListener('click', () => dialog.close());
  const onKey = (e: KeyboardEvent) => {
    if (e.key !== '?' || e.ctrlKey || e.metaKey || e.altKey) return;
    const t = e.target as HTMLElement;
    if (t.closest('textarea, [contenteditable], input:not([type=checkbox]):not([type=range])'))
      return;
    e.preventDefault();
    toggle();
  };
  document.addEventListener('keydown', onKey);
  return {
    dispose() {
      document.removeEventListener('keydown', onKey);
      dialog.remove();
      button.remove();
    },
  };
}
