"""A script every HTML page nseca writes carries, so a headless browser can check it.

After the page's load event the script records on ``<body>``:

* ``data-images-total`` / ``data-images-loaded`` — images on the page and those decoded;
* ``data-tables`` — the number of tables;
* ``data-overflow`` — elements whose right edge passes the viewport's width (0 on a page
  that fits), and ``data-overflow-what`` naming up to five of them (``tag#id.class``);
* ``data-sections`` / ``data-sections-with-keys`` — ``<section class="stage">`` elements
  and those holding a ``table.key-numbers``;
* ``data-glance-bottom`` — the bottom of the at-a-glance table and its legend
  (``#glance``) in CSS pixels from the top of the page (absent without one): within the
  window's height, it is above the fold.

:func:`tests.browser.page_facts` reads them back from the DOM Chromium dumps.
"""

from __future__ import annotations

PAGE_CHECK_SCRIPT = """<script>
window.addEventListener('load', function () {
  var b = document.body, width = document.documentElement.clientWidth;
  var imgs = Array.prototype.slice.call(document.images);
  var ok = imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; });
  b.setAttribute('data-images-total', String(imgs.length));
  b.setAttribute('data-images-loaded', String(ok.length));
  b.setAttribute('data-tables', String(document.querySelectorAll('table').length));
  var wide = [];
  Array.prototype.forEach.call(b.querySelectorAll('*'), function (el) {
    if (el.closest('details:not([open])')) { return; }
    var r = el.getBoundingClientRect();
    if (r.width > 0 && r.right > width + 1) {
      wide.push(el.tagName.toLowerCase() + (el.id ? '#' + el.id : '') +
                (el.className && typeof el.className === 'string'
                 ? '.' + el.className.split(' ').join('.') : ''));
    }
  });
  b.setAttribute('data-overflow', String(wide.length));
  b.setAttribute('data-overflow-what', wide.slice(0, 5).join(' '));
  var sections = document.querySelectorAll('section.stage');
  var keyed = Array.prototype.filter.call(sections, function (s) {
    return s.querySelector('table.key-numbers') !== null;
  });
  b.setAttribute('data-sections', String(sections.length));
  b.setAttribute('data-sections-with-keys', String(keyed.length));
  var glance = document.getElementById('glance');
  if (glance !== null) {
    var g = glance.getBoundingClientRect();
    b.setAttribute('data-glance-bottom', String(Math.ceil(g.bottom + window.scrollY)));
  }
});
</script>"""
