/** Tiny DOM helpers: every control gets a visible label (its accessible name). */
export function el<K extends keyof HTMLElementTagNameMap>(
  tag: K,
  attrs: Record<string, string> = {},
  ...children: (Node | string)[]
): HTMLElementTagNameMap[K] {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  e.append(...children);
  return e;
}

export function range(
  label: string,
  min: number,
  max: number,
  step: number,
  value: number,
  onInput: (v: number) => void,
): { root: HTMLLabelElement; input: HTMLInputElement } {
  const input = el('input', {
    type: 'range',
    min: String(min),
    max: String(max),
    step: String(step),
    value: String(value),
  });
  input.addEventListener('input', () => onInput(Number(input.value)));
  return { root: el('label', {}, label, input), input };
}

export function checkbox(
  label: string,
  checked: boolean,
  onChange: (v: boolean) => void,
): { root: HTMLLabelElement; input: HTMLInputElement } {
  const input = el('input', { type: 'checkbox' });
  input.checked = checked;
  input.addEventListener('change', () => onChange(input.checked));
  return { root: el('label', { class: 'inline' }, input, label), input };
}

export function select(
  label: string,
  options: readonly string[],
  value: string,
  onChange: (v: string) => void,
): { root: HTMLLabelElement; input: HTMLSelectElement } {
  const input = el('select');
  for (const o of options) input.add(new Option(o, o, false, o === value));
  input.addEventListener('change', () => onChange(input.value));
  return { root: el('label', {}, label, input), input };
}

export function section(title: string, ...children: Node[]): HTMLElement {
  return el('section', { 'aria-label': title }, el('h2', {}, title), ...children);
}

/**
 * Set a property only when it differs: refreshing a control to the value it shows must not
 * mutate the DOM (a mutation costs a style and layout pass, on every remote update).
 */
export function assign<E extends object, K extends keyof E>(e: E, key: K, value: E[K]): void {
  if (e[key] !== value) e[key] = value;
}

/** The page's localStorage, or null where it is refused (a sandboxed frame, privacy settings). */
export function safeStorage(): Storage | null {
  try {
    return window.localStorage;
  } catch {
    return null;
  }
}
