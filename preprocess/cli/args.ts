/** The CLIs' flags and their one way to fail. */
export { parseFlags } from '../../app/shared/cliFlags.ts';

export function fail(message: string): never {
  process.stderr.write(`error: ${message}\n`);
  process.exit(1);
}
