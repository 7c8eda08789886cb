/**
 * Open from PACS's section (app/renderer/ui/pacsPanel.ts) as the e2e files find it, as a user
 * does: the region by its name, its alert and status lines, its buttons by their names.
 */
import type { Page } from 'playwright-core';

/** The section of the page `page()` gives now (a file's page is made in its beforeAll). */
export function pacsPanel(page: () => Page) {
  const section = () => page().locator('section[aria-label="Open from PACS"]');
  return {
    section,
    alert: () => section().locator('[role="alert"]'),
    status: () => section().locator('.pacs-status'),
    button: (name: string) => section().getByRole('button', { name, exact: true }),
  };
}
