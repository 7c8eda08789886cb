/** The writers' checks: a patch against its table, before anything is written. Pure. */
import { describeField, isValid, type Field } from '../schema/fields.ts';

/** A writer's refusal: nothing is written. */
export function assertScene(ok: boolean, what: string): void {
  if (!ok) throw new RangeError(`invalid scene value: ${what}`);
}

/** Check a patch against a table (unknown keys and invalid values throw, nothing is written). */
export function checkPatch(table: Record<string, Field>, patch: object, path: string): void {
  for (const [k, v] of Object.entries(patch)) {
    const f = Object.hasOwn(table, k) ? table[k] : undefined;
    assertScene(
      !!f && isValid(f, v),
      `${path}${k}${f ? ` must be ${describeField(f)}` : ' is unknown'}`,
    );
  }
}
